//! The hard-case suite (`src/hard_cases/`, also `dirocc selftest`), on
//! lavapipe with validation and synchronization validation: every case's
//! checks must hold, and no case may raise a validation message.

mod common;

use dirocc::hard_cases::{all, run, table, Case, Check, Ctx};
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

/// The harness itself: a case with no checks of its own fails (validation's
/// check, added to every case, must not carry it), and a failed check or
/// an error fails its case.
#[test]
fn a_case_fails_without_checks_or_with_a_failed_one() {
    let _l = common::lock();
    let ctx = Ctx::new(common::gpu(), Shaders::embedded());
    let case = |checks: fn() -> dirocc::Result<Vec<Check>>| Case {
        area: "harness",
        name: "probe".into(),
        run: Box::new(move |_: &Ctx| checks()),
    };
    let empty = run(&ctx, &case(|| Ok(vec![])));
    assert!(!empty.passed() && empty.error.as_deref() == Some("the case returned no checks"), "{:?}", empty.error);
    assert!(!run(&ctx, &case(|| Ok(vec![Check::at_most("x", 2.0, 1.0)]))).passed());
    assert!(!run(&ctx, &case(|| Err(dirocc::Error::Invalid("stop".into())))).passed());
    assert!(run(&ctx, &case(|| Ok(vec![Check::at_least("x", 2.0, 1.0)]))).passed());
}
