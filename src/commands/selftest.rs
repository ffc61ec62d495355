//! `dirocc selftest`: the hard-case suite (docs/hard_cases.md) as a table;
//! fails when any case fails.

use crate::app::{print_stdout, DeviceArgs};
use crate::error::{Error, Result};
use crate::gpu::{Context, GpuOptions};
use crate::shaders::Shaders;
use clap::Args;

#[derive(Args, Debug, Clone)]
pub struct SelftestArgs {
    /// Only the cases whose "area: name" contains this text.
    #[arg(long, value_name = "TEXT")]
    pub only: Option<String>,
    /// With --validate, a validation message fails the case it came in.
    #[command(flatten)]
    pub gpu: DeviceArgs,
}

pub fn run(args: &SelftestArgs) -> Result<()> {
    use crate::hard_cases::{all, run, table, Ctx};
    let gpu = Context::new(&GpuOptions { device: args.gpu.device.clone(), validate: args.gpu.validate })?;
    println!(
        "device: {} ({}); validation {}",
        gpu.info.name,
        gpu.info.driver_info,
        if args.gpu.validate { "on" } else { "off" }
    );
    let ctx = Ctx::new(gpu, Shaders::embedded());
    let t0 = std::time::Instant::now();
    let cases: Vec<_> = all()
        .into_iter()
        .filter(|c| args.only.as_ref().is_none_or(|o| format!("{}: {}", c.area, c.name).contains(o.as_str())))
        .collect();
    if cases.is_empty() {
        return Err(Error::Invalid(format!("--only {:?}: no hard case matches", args.only.as_deref().unwrap_or(""))));
    }
    let results: Vec<_> = cases.iter().map(|c| run(&ctx, c)).collect();
    print_stdout(&table(&results))?;
    let failed: Vec<String> =
        results.iter().filter(|r| !r.passed()).map(|r| format!("{}: {}", r.area, r.name)).collect();
    println!("{} cases, {} failed, {:.1} s", results.len(), failed.len(), t0.elapsed().as_secs_f64());
    if failed.is_empty() {
        Ok(())
    } else {
        Err(Error::Invalid(format!("{} of {} hard cases failed: {}", failed.len(), results.len(), failed.join("; "))))
    }
}
