//! Throughput of the whole step on a bonded hexagonal lattice compressed
//! between platens, contact detection live. Prints one JSON object.
//!
//!     cargo bench -p grainlink --bench lattice -- [discs] [steps] [threads] [baseline|avx2|avx512] [linear_softening]
//!
//! Defaults: 10 000 discs, 2 000 steps, 1 thread, the widest vector
//! instructions the processor has, the paper's bond law. `grainlink bench`
//! runs the same.

#[global_allocator]
static ALLOCATOR: grainlink::huge_pages::HugePages = grainlink::huge_pages::HugePages;

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let discs = *args.first().unwrap_or(&10_000);
    let steps = *args.get(1).unwrap_or(&2000) as u64;
    let threads = *args.get(2).unwrap_or(&1);
    // Words (cargo passes `--bench` too): an instruction set or a bond law's type.
    let (mut isa, mut law) = (None, grainlink::bond::BondLawKind::default());
    for word in std::env::args().skip(1).filter(|a| a.parse::<usize>().is_err() && !a.starts_with('-')) {
        match word.parse::<grainlink::sim::InstructionSet>() {
            Ok(set) => isa = Some(set),
            Err(_) => law = grainlink::bond::BondLawKind::by_name(&word).unwrap_or_else(|e| panic!("{e}")),
        }
    }
    let report = grainlink::bench::lattice_benchmark(discs, steps, threads, isa, law).expect("valid lattice");
    println!("{}", serde_json::to_string(&report).expect("report serialises"));
}
