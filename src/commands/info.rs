//! `dirocc info`: the Vulkan devices, the chosen one's driver, its limits
//! and the optional features later passes use.

use crate::app::DeviceArgs;
use crate::error::Result;
use crate::gpu::{Context, GpuOptions};

pub fn run(args: &DeviceArgs) -> Result<()> {
    let gpu = Context::new(&GpuOptions { device: args.device.clone(), validate: args.validate })?;
    println!("devices:");
    for (i, (_, name, kind)) in crate::gpu::list_devices(&gpu.instance)?.iter().enumerate() {
        let mark = if i == gpu.info.index { "*" } else { " " };
        println!(" {mark} {i}: {name} ({kind:?})");
    }
    let d = &gpu.info;
    println!("device:            {} ({})", d.name, d.device_type);
    println!("driver:            {} {}", d.driver_name, d.driver_info);
    println!("api:               {}", d.api_version);
    println!("timestamps:        period {} ns, {} valid bits", d.timestamp_period_ns, d.timestamp_valid_bits);
    println!("max 3D image:      {}", d.max_image_dimension_3d);
    println!("max workgroup:     {} invocations", d.max_compute_workgroup_invocations);
    println!("shared memory:     {} bytes per workgroup", d.max_compute_shared_memory_size);
    println!("push constants:    {} bytes", d.max_push_constants_size);
    println!("geometry shaders:  {}", yes(d.geometry_shader));
    println!("fragment stores:   {}", yes(d.fragment_stores_and_atomics));
    println!(
        "conservative rasterization: {} (voxelizer auto = {})",
        yes(d.conservative_rasterization),
        if d.conservative_rasterization { "hardware" } else { "emulated" }
    );
    Ok(())
}

fn yes(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}
