//! The evaluator's internals: the register file's size and the two
//! instruction-set builds of the kernels. Its behaviour against the
//! reference interpreter is tested in tests/it/eval_reference.rs.

use super::*;
use crate::driver::{CompileOptions, compile_source};
use crate::schema::humanoid;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

// The one random-batch helper, shared with the integration tests (it names
// the crate `pbrsc`, which lib.rs makes resolve here too).
#[path = "../../tests/it/support/batch.rs"]
mod batch;
use batch::random_batch;

const SHAPED: &str = include_str!("../../specs/shaped.reward");

#[test]
fn the_study_programs_registers_fit_in_l1() {
    // A chunk's working set is its register file; it must stay in a 32 KiB L1.
    let compiled =
        compile_source("specs/shaped.reward", SHAPED, &CompileOptions::default()).unwrap();
    let roots: Vec<_> = compiled
        .program
        .term_defs()
        .iter()
        .map(|d| d.value)
        .collect();
    let code = codegen::generate(&compiled.program, &roots, false);
    let bytes = code.n_regs * CHUNK * std::mem::size_of::<f32>();
    assert!(
        bytes <= 32 << 10,
        "{} registers of {CHUNK} lanes: {bytes} bytes",
        code.n_regs
    );
}

#[test]
fn every_instruction_set_gives_bit_identical_rewards() {
    // The kernels use no fused multiply-add and no approximation, so the AVX2
    // build of the kernels must equal the baseline build bit for bit.
    if Isa::detect() == Isa::Baseline {
        return; // nothing else to compare on this CPU
    }
    let compiled =
        compile_source("specs/shaped.reward", SHAPED, &CompileOptions::default()).unwrap();
    let schema = humanoid();
    let n = 300;
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let batches: Vec<SignalBatch> = (0..4).map(|_| random_batch(&mut rng, n, 0.1)).collect();
    let mut wide = Evaluator::new(&compiled.program, &schema, n).unwrap();
    let mut baseline = Evaluator::new(&compiled.program, &schema, n).unwrap();
    baseline.isa = Isa::Baseline;
    wide.reset_all(&batches[0]);
    baseline.reset_all(&batches[0]);
    for batch in &batches[1..] {
        let want: Vec<u32> = baseline
            .eval(batch)
            .terms
            .iter()
            .map(|x| x.to_bits())
            .collect();
        let got: Vec<u32> = wide.eval(batch).terms.iter().map(|x| x.to_bits()).collect();
        assert_eq!(got, want);
    }
}
