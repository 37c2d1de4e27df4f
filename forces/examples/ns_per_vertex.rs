//! Prints the median cost of all moduli together, in ns per vertex per step:
//! `cargo run --release -p oif-forces --example ns_per_vertex -- LEVEL THREADS STEPS`
//! (`OIF_BENCH_ONLY=stretching,bending` restricts the set of moduli).

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("whole numbers"))
        .collect();
    let (level, threads, steps) = match args[..] {
        [l, t, s] => (l as u32, t, s),
        _ => (5, 1, 200),
    };
    // OIF_BENCH_ONLY=name,name restricts the set (for profiling one law).
    let mut specs = oif_forces::bench::specs();
    if let Ok(only) = std::env::var("OIF_BENCH_ONLY") {
        specs.retain(|s| only.split(',').any(|n| n == s.name()));
    }
    match oif_forces::bench::ns_per_vertex_of(&specs, level, threads, steps) {
        Ok(ns) => println!(
            "{ns:.1} ns per vertex per step (icosphere level {level}, {threads} thread(s), {steps} steps)"
        ),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
