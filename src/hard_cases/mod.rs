//! The named hard-case suite (issue 13): inputs at the edges of what each
//! stage handles, each checked against an analytic value or the stage's
//! f64 CPU twin. One list, run by `tests/hard_cases.rs` (validation on)
//! and by `dirocc selftest` (which prints the table).
//!
//! A case returns its checks; every check is a measured value against a
//! stated bound, and each case checks both sides of its property (nothing
//! missed *and* nothing extra) plus the finiteness of every output value.
//! Bounds are written as the value measured on lavapipe (2026-12-16) times
//! a stated margin, next to the check.

mod cone_trace;
mod frame;
mod lights;
mod prefilter;
mod traced;
mod upsample;
mod voxelizer;

use crate::error::Result;
use crate::gpu::Gpu;
use crate::shaders::Shaders;
use std::any::Any;
use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;

/// What a case runs on.
/// What a case runs: its checks, or the error that stopped it.
pub type CaseFn = Box<dyn Fn(&Ctx) -> Result<Vec<Check>>>;

pub struct Ctx {
    pub gpu: Gpu,
    pub shaders: Shaders,
    /// Results several cases measure on (one frame, several properties).
    shared: RefCell<HashMap<&'static str, Rc<dyn Any>>>,
}

impl Ctx {
    pub fn new(gpu: Gpu, shaders: Shaders) -> Ctx {
        Ctx { gpu, shaders, shared: RefCell::default() }
    }

    /// `make()` once per key for all cases, then the same value.
    pub fn shared<T: 'static>(&self, key: &'static str, make: impl FnOnce() -> Result<T>) -> Result<Rc<T>> {
        if let Some(v) = self.shared.borrow().get(key).and_then(|v| v.clone().downcast::<T>().ok()) {
            return Ok(v);
        }
        let v = Rc::new(make()?);
        self.shared.borrow_mut().insert(key, v.clone());
        Ok(v)
    }
}

/// One named case of one area.
pub struct Case {
    pub area: &'static str,
    pub name: String,
    pub run: CaseFn,
}

impl Case {
    pub fn new(
        area: &'static str,
        name: impl Into<String>,
        run: impl Fn(&Ctx) -> Result<Vec<Check>> + 'static,
    ) -> Case {
        Case { area, name: name.into(), run: Box::new(run) }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    AtMost(f64),
    AtLeast(f64),
}

/// A measured value and the bound it must keep (a NaN never passes).
#[derive(Clone, Debug)]
pub struct Check {
    pub what: String,
    pub measured: f64,
    pub bound: Bound,
}

impl Check {
    pub fn at_most(what: impl Into<String>, measured: f64, bound: f64) -> Check {
        Check { what: what.into(), measured, bound: Bound::AtMost(bound) }
    }

    /// For counts that keep a case from passing vacuously (enough pixels
    /// tested, enough occlusion to see).
    pub fn at_least(what: impl Into<String>, measured: f64, bound: f64) -> Check {
        Check { what: what.into(), measured, bound: Bound::AtLeast(bound) }
    }

    /// Every value finite: the count of those that are not, against 0.
    pub fn finite<'a>(what: &str, values: impl IntoIterator<Item = &'a f32>) -> Check {
        let bad = values.into_iter().filter(|v| !v.is_finite()).count();
        Check::at_most(format!("non-finite {what}"), bad as f64, 0.0)
    }

    pub fn passed(&self) -> bool {
        match self.bound {
            Bound::AtMost(b) => self.measured <= b,
            Bound::AtLeast(b) => self.measured >= b,
        }
    }
}

/// What one case did: its checks, or the error that stopped it.
pub struct CaseResult {
    pub area: &'static str,
    pub name: String,
    pub checks: Vec<Check>,
    pub error: Option<String>,
    pub seconds: f64,
}

impl CaseResult {
    pub fn passed(&self) -> bool {
        self.error.is_none() && self.checks.iter().all(Check::passed)
    }
}

/// Every case, in table order.
pub fn all() -> Vec<Case> {
    [voxelizer::cases(), frame::cases(), prefilter::cases(), cone_trace::cases(), upsample::cases(), lights::cases()]
        .into_iter()
        .flatten()
        .collect()
}

/// Runs one case. With validation on, a message the layers report while
/// it runs fails it (as a check, so the table shows it).
pub fn run(ctx: &Ctx, case: &Case) -> CaseResult {
    let before = ctx.gpu.validation_messages();
    let t0 = std::time::Instant::now();
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| (case.run)(ctx)));
    let (mut checks, error) = match outcome {
        // A case that checks nothing must not pass on the validation check alone.
        Ok(Ok(checks)) if checks.is_empty() => (checks, Some("the case returned no checks".into())),
        Ok(Ok(checks)) => (checks, None),
        Ok(Err(e)) => (Vec::new(), Some(e.to_string())),
        Err(p) => (Vec::new(), Some(panic_text(&p))),
    };
    if ctx.gpu.validation_enabled {
        let messages = ctx.gpu.validation_messages() - before;
        checks.push(Check::at_most("validation messages", messages as f64, 0.0));
    }
    CaseResult { area: case.area, name: case.name.clone(), checks, error, seconds: t0.elapsed().as_secs_f64() }
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    let text = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
    format!("panicked: {}", text.unwrap_or_else(|| "(no message)".into()))
}

/// The table: one row per check, the case named on its first row.
pub fn table(results: &[CaseResult]) -> String {
    let mut out = String::from("| case | check | measured | bound | |\n|---|---|---|---|---|\n");
    for r in results {
        let name = format!("{}: {}", r.area, r.name);
        if let Some(e) = &r.error {
            out += &format!("| {name} | error: {} | | | FAIL |\n", e.replace('|', "\\|"));
        }
        for (i, c) in r.checks.iter().enumerate() {
            let shown = if i == 0 { name.as_str() } else { "" };
            let bound = match c.bound {
                Bound::AtMost(b) => format!("≤ {}", number(b)),
                Bound::AtLeast(b) => format!("≥ {}", number(b)),
            };
            let verdict = if c.passed() { "pass" } else { "FAIL" };
            // Check names hold |x| (absolute values): escaped, so the table stays markdown.
            let what = c.what.replace('|', "\\|");
            out += &format!("| {shown} | {what} | {} | {bound} | {verdict} |\n", number(c.measured));
        }
    }
    out
}

/// Integers as integers, the rest in three significant digits.
fn number(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e9 {
        format!("{v}")
    } else {
        format!("{v:.2e}")
    }
}
