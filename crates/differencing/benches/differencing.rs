//! Per-epoch DD formation latency (written below once the synthetic generator lands).
fn main() {}
