//! Throughput of the whole step on a bonded hexagonal lattice compressed
//! between platens, contact detection live. Prints one JSON object.
//!
//!     cargo bench -p grainlink --bench lattice -- [discs] [steps] [threads]
//!
//! Defaults: 10 000 discs, 2 000 steps, 1 thread. `grainlink bench` runs the same.

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let discs = *args.first().unwrap_or(&10_000);
    let steps = *args.get(1).unwrap_or(&2000) as u64;
    let threads = *args.get(2).unwrap_or(&1);
    let report = grainlink::bench::lattice_benchmark(discs, steps, threads).expect("valid lattice");
    println!("{}", serde_json::to_string(&report).expect("report serialises"));
}
