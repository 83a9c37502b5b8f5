//! A sample large enough for every path of the step taken only at scale
//! (cache hints from 2^18 grains, many chunks per thread): the benchmark's
//! compressed lattice gives the same bits on one thread and on two, on
//! every instruction set the processor has.

use grainlink::bench::lattice_benchmark;
use grainlink::bond::BondLawKind;
use grainlink::sim::InstructionSet;

#[test]
fn a_lattice_of_270_000_discs_gives_the_same_bits_on_one_and_two_threads() {
    let one = lattice_benchmark(270_000, 30, 1, None, BondLawKind::default()).unwrap();
    assert!(one.discs >= 1 << 18, "{} discs: below the cache hints' threshold", one.discs);
    let two = lattice_benchmark(270_000, 30, 2, None, BondLawKind::default()).unwrap();
    assert_eq!(one.state_digest, two.state_digest, "1 and 2 threads");
    let baseline = lattice_benchmark(270_000, 30, 2, Some(InstructionSet::Baseline), BondLawKind::default()).unwrap();
    assert_eq!(one.state_digest, baseline.state_digest, "the widest instruction set and the baseline");
}
