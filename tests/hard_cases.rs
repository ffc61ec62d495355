//! The hard-case suite (`src/hard_cases/`, also `dirocc selftest`), on
//! lavapipe with validation and synchronization validation: every case's
//! checks must hold, and no case may raise a validation message.

mod common;

use dirocc::hard_cases::{all, run, table, Ctx};
use dirocc::shaders::Shaders;

#[test]
fn every_hard_case_holds() {
    let _l = common::lock();
    let ctx = Ctx::new(common::gpu(), Shaders::embedded());
    let cases = all();
    let results: Vec<_> = cases.iter().map(|c| run(&ctx, c)).collect();
    println!("{}", table(&results));
    let failed: Vec<String> =
        results.iter().filter(|r| !r.passed()).map(|r| format!("{}: {}", r.area, r.name)).collect();
    for r in &results {
        println!("{:>6.2} s  {}: {}", r.seconds, r.area, r.name);
    }
    assert!(cases.len() >= 25, "{} hard cases; the suite promises at least 25", cases.len());
    assert!(failed.is_empty(), "failed: {failed:?}\nvalidation log:\n{}", ctx.gpu.validation_log().join("\n---\n"));
    common::assert_no_validation_messages(&ctx.gpu);
}
