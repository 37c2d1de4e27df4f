//! Shared helpers for oif's cross-crate integration tests (the tests live in `tests/tests/`).
