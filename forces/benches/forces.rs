//! Benchmarks of the elastic moduli (filled in below).
fn main() {}
