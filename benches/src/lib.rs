//! The criterion benchmarks of the models, apart from the crates they measure so that building
//! and testing the workspace never builds criterion. No API: the benchmarks are
//! `benches/*.rs`, run with `cargo bench -p benches --bench fsd` (one FSD damper), `--bench
//! contact` (the wheel–rail contact and creep) and `--bench loco` (the locomotive with four
//! Maxwell dampers in the loop).
