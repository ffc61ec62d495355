//! The environment on the GPU and the tables its prefilters integrate
//! (`irradiance_integrate.glsl`, `env_tables.glsl`): L·dω per texel, the
//! texel-centre angles, a two-level block table (the classic prefilter)
//! and per-row prefix sums (the sector prefilter). Read by
//! `env_irradiance`, `light_extract` (which writes a residual's), the
//! sector prefilter and the probes.

use crate::env::{texel_direction, EnvMap};
use crate::error::{Error, Result};
use crate::gpu::{
    download_buffer, upload_buffer, upload_image, vk, Bind, Buffer, Gpu, Image, ImageDesc, MemoryLocation,
};
use crate::graph::{BufferId, FrameGraph, ImportState, ResourceStates};
use glam::DVec3;

/// Block sides of the two-level acceleration table (`src/shader_constants.rs`, the
/// shaders' `COARSE`/`FINE`): few coarse blocks to visit per normal, and
/// small fine blocks where the horizon cuts through.
pub(crate) const COARSE: u32 = crate::shader_constants::ENV_COARSE_BLOCK;
pub(crate) const FINE: u32 = crate::shader_constants::ENV_FINE_BLOCK;
/// Floats per entry of the row prefix sums (`src/shader_constants.rs`).
pub const ROW_ENTRY: usize = crate::shader_constants::ENV_ROW_ENTRY as usize;
// Three sums per channel (`row_tables`).
const _: () = assert!(ROW_ENTRY == 9);

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct Block {
    d_r: [f32; 4],
    d_g: [f32; 4],
    d_b: [f32; 4],
    cone: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<Block>() == 64);

crate::push_block! {
    pub(crate) struct Push {
        env: [u32; 4],
        map: [u32; 4],
        /// Sector passes only: cones K, sectors N, sector borders.
        set: [u32; 4],
        /// Rows of the rotation from world directions to the map's.
        map_from_world: [[f32; 4]; 3],
    }
}

/// The environment on the GPU: the texels as a sampled image (for the sky)
/// and the prefilter tables.
pub struct EnvGpu {
    pub image: Image,
    pub tables: EnvTables,
}

impl EnvGpu {
    pub fn upload(gpu: &Gpu, env: &EnvMap) -> Result<EnvGpu> {
        check_texels(env)?;
        let usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST;
        let desc = ImageDesc::d2(vk::Format::R32G32B32A32_SFLOAT, env.width, env.height, usage);
        let image = Image::new(gpu, &format!("env {}", env.name), desc)?;
        upload_image(gpu, &image, bytemuck::cast_slice(&env.texels))?;
        Ok(EnvGpu { image, tables: EnvTables::upload(gpu, env)? })
    }
}

fn check_texels(env: &EnvMap) -> Result<()> {
    if env.width == 0 || env.height == 0 || env.texels.len() != (env.width * env.height) as usize {
        return Err(Error::Invalid(format!("environment {:?} has no texels", env.name)));
    }
    Ok(())
}

/// Bytes of each of a `w`×`h` map's two row prefix tables (`env_tables.glsl`).
fn row_bytes(w: u32, h: u32) -> u64 {
    (w as u64 + 1) * h as u64 * ROW_ENTRY as u64 * 4
}

/// The row prefix sums take 36 bytes per texel in each of two storage
/// buffers: a map too large for the device's binding range is refused by
/// name (README, `--env`). The sector prefilter keeps texel indices of a
/// row in 16 bits.
fn check_row_range(gpu: &Gpu, env: &EnvMap) -> Result<()> {
    if env.width > u16::MAX as u32 {
        return Err(Error::Invalid(format!(
            "environment {:?} is {} texels wide: the sector prefilter takes at most {}",
            env.name,
            env.width,
            u16::MAX
        )));
    }
    let (bytes, limit) = (row_bytes(env.width, env.height), gpu.info.max_storage_buffer_range as u64);
    if bytes > limit {
        return Err(Error::Invalid(format!(
            "environment {:?} is {}x{}: each table of its row prefix sums would take {:.1} MiB, above the {:.1} \
             MiB a storage buffer of {} may bind; downsample the map",
            env.name,
            env.width,
            env.height,
            bytes as f64 / 1048576.0,
            limit as f64 / 1048576.0,
            gpu.info.name
        )));
    }
    Ok(())
}

/// What the prefilters integrate (`irradiance_integrate.glsl`,
/// `sectors.glsl`): L·dω per texel, the texel-centre angles, the two-level
/// block table and the row prefix sums. Built on the CPU for a loaded map,
/// or written by `light_extract` for a residual.
pub struct EnvTables {
    pub name: String,
    pub(crate) blocks: Buffer,
    pub(crate) angles: Buffer,
    pub(crate) weighted: Buffer,
    pub(crate) rows_high: Buffer,
    pub(crate) rows_low: Buffer,
    /// Coarse blocks x, y; fine blocks x, y.
    pub(crate) blocks_xy: [u32; 4],
    pub size: [u32; 2],
    /// How the map lies in the world: a map direction d is the world's
    /// `world_from_map · d` (a rotation; identity as uploaded). The
    /// prefilters integrate at world normals in the world's tangent frames
    /// (env_push.glsl).
    pub world_from_map: glam::Mat3,
    /// Holds contents outside any frame graph: uploaded, or written and
    /// released by a one-off run. Pass-written tables start without.
    ready: bool,
}

/// The tables' contents as the shaders see them (one `Block` = 4 vec4:
/// Σ L_r dω l, Σ L_g dω l, Σ L_b dω l, covering cone; one row entry =
/// `ENV_ROW_ENTRY` floats in each of the high and low tables, `env_tables.glsl`).
#[derive(Clone, Debug, PartialEq)]
pub struct TableData {
    pub blocks: Vec<[[f32; 4]; 4]>,
    pub weighted: Vec<[f32; 4]>,
    pub rows_high: Vec<f32>,
    pub rows_low: Vec<f32>,
}

impl TableData {
    /// What `EnvTables::upload` builds for `env`, on the CPU.
    pub fn of(env: &EnvMap) -> TableData {
        let blocks = block_table(env).0.iter().map(|b| [b.d_r, b.d_g, b.d_b, b.cone]).collect();
        let (rows_high, rows_low) = row_tables(env);
        TableData { blocks, weighted: weighted(env), rows_high, rows_low }
    }
}

impl EnvTables {
    pub fn upload(gpu: &Gpu, env: &EnvMap) -> Result<EnvTables> {
        check_texels(env)?;
        check_row_range(gpu, env)?;
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let (table, blocks_xy) = block_table(env);
        let (high, low) = row_tables(env);
        let name = format!("env {}", env.name);
        Ok(EnvTables {
            blocks: upload_buffer(gpu, &format!("{name} blocks"), bytemuck::cast_slice(&table), storage)?,
            angles: upload_buffer(gpu, &format!("{name} angles"), bytemuck::cast_slice(&angle_table(env)), storage)?,
            weighted: upload_buffer(gpu, &format!("{name} weighted"), bytemuck::cast_slice(&weighted(env)), storage)?,
            rows_high: upload_buffer(gpu, &format!("{name} rows high"), bytemuck::cast_slice(&high), storage)?,
            rows_low: upload_buffer(gpu, &format!("{name} rows low"), bytemuck::cast_slice(&low), storage)?,
            name,
            blocks_xy,
            size: [env.width, env.height],
            world_from_map: glam::Mat3::IDENTITY,
            ready: true,
        })
    }

    /// Tables of `name` with the layout of `like`'s map, for a pass to fill
    /// in: the angles (geometry only) are uploaded, blocks and texels are
    /// not, and the graph rejects a read before the pass has written them.
    pub(crate) fn for_pass(gpu: &Gpu, name: &str, like: &EnvMap) -> Result<EnvTables> {
        check_texels(like)?;
        check_row_range(gpu, like)?;
        // TRANSFER_SRC: `read_back` (tests compare them with `TableData::of`).
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC;
        let (w, h) = (like.width, like.height);
        let blocks_xy = block_counts(w, h);
        let blocks = (blocks_xy[0] * blocks_xy[1] + blocks_xy[2] * blocks_xy[3]) as u64;
        let device = |what: &str, bytes: u64| {
            Buffer::new(gpu, &format!("{name} {what}"), bytes, storage, MemoryLocation::GpuOnly)
        };
        Ok(EnvTables {
            blocks: device("blocks", blocks * std::mem::size_of::<Block>() as u64)?,
            angles: upload_buffer(gpu, &format!("{name} angles"), bytemuck::cast_slice(&angle_table(like)), storage)?,
            weighted: device("weighted", (w * h) as u64 * 16)?,
            rows_high: device("rows high", row_bytes(w, h))?,
            rows_low: device("rows low", row_bytes(w, h))?,
            name: name.to_string(),
            blocks_xy,
            size: [w, h],
            world_from_map: glam::Mat3::IDENTITY,
            ready: false,
        })
    }

    /// After a one-off submission wrote and released the tables.
    pub(crate) fn mark_ready(&mut self) {
        self.ready = true;
    }

    /// The pass-written tables' contents (see `TableData::of` for the CPU's).
    pub fn read_back(&self, gpu: &Gpu) -> Result<TableData> {
        let blocks = download_buffer(gpu, &self.blocks)?;
        let weighted = download_buffer(gpu, &self.weighted)?;
        let high = download_buffer(gpu, &self.rows_high)?;
        let low = download_buffer(gpu, &self.rows_low)?;
        Ok(TableData {
            blocks: bytemuck::cast_slice::<u8, [[f32; 4]; 4]>(&blocks).to_vec(),
            weighted: bytemuck::cast_slice::<u8, [f32; 4]>(&weighted).to_vec(),
            rows_high: bytemuck::cast_slice::<u8, f32>(&high).to_vec(),
            rows_low: bytemuck::cast_slice::<u8, f32>(&low).to_vec(),
        })
    }

    pub(crate) fn push(&self, map: [u32; 2], probes: u32, set: [u32; 3]) -> Push {
        Push {
            env: [self.size[0], self.size[1], self.blocks_xy[0], self.blocks_xy[1]],
            map: [map[0], map[1], self.blocks_xy[2], probes],
            set: [set[0], set[1], set[2], 0],
            // Rows of the transpose: the columns.
            map_from_world: [self.world_from_map.x_axis, self.world_from_map.y_axis, self.world_from_map.z_axis]
                .map(|c| c.extend(0.0).to_array()),
        }
    }

    /// The classic prefilter's tables bound directly (probes outside the
    /// graph), in binding order 0..3 of irradiance_integrate.glsl.
    pub(crate) fn table_binds(&self) -> [Bind<'_>; 3] {
        [Bind::StorageBuffer(&self.blocks), Bind::StorageBuffer(&self.angles), Bind::StorageBuffer(&self.weighted)]
    }

    /// The sector prefilter's tables bound directly, in binding order 0..2
    /// of sectors.glsl: angles, rows high, rows low.
    pub(crate) fn row_binds(&self) -> [Bind<'_>; 3] {
        [Bind::StorageBuffer(&self.angles), Bind::StorageBuffer(&self.rows_high), Bind::StorageBuffer(&self.rows_low)]
    }

    /// Names of the resources `import` declares, in its order.
    pub(crate) fn resource_names(&self) -> [String; 5] {
        ["blocks", "angles", "weighted", "rows high", "rows low"].map(|what| format!("{} {what}", self.name))
    }

    /// The prefilter tables as graph resources: blocks, angles, weighted,
    /// rows high, rows low.
    /// They enter in the state an earlier frame left them in (`states`),
    /// else ready if they hold contents, else undefined (a pass must write
    /// them first). The angles are always uploaded.
    pub(crate) fn import<'a>(&'a self, g: &mut FrameGraph<'a>, states: &ResourceStates) -> [BufferId; 5] {
        let [blocks, angles, weighted, high, low] = self.resource_names();
        let mut import = |name: String, buffer: &'a Buffer, ready: bool| {
            let state = states.import_or(&name, if ready { ImportState::Ready } else { ImportState::Undefined });
            g.import_buffer(&name, buffer, state)
        };
        [
            import(blocks, &self.blocks, self.ready),
            import(angles, &self.angles, true),
            import(weighted, &self.weighted, self.ready),
            import(high, &self.rows_high, self.ready),
            import(low, &self.rows_low, self.ready),
        ]
    }
}

/// L · dω per texel (f64 product, stored f32).
fn weighted(env: &EnvMap) -> Vec<[f32; 4]> {
    let (w, h) = (env.width, env.height);
    (0..h)
        .flat_map(|y| {
            let dw = crate::env::row_solid_angle(w, h, y);
            (0..w).map(move |x| (x, y, dw))
        })
        .map(|(x, y, dw)| {
            let t = env.texel(x, y);
            [(t[0] as f64 * dw) as f32, (t[1] as f64 * dw) as f32, (t[2] as f64 * dw) as f32, 0.0]
        })
        .collect()
}

/// Texel-centre angles per row and column, in f64 (see `irradiance_integrate.glsl`).
fn angle_table(env: &EnvMap) -> Vec<[f32; 4]> {
    let (w, h) = (env.width, env.height);
    let rows = (0..h).map(|y| {
        let d = texel_direction(w, h, 0, y);
        let sin_t = (1.0 - d.y * d.y).max(0.0).sqrt();
        [d.y as f32, sin_t as f32, crate::env::row_solid_angle(w, h, y) as f32, 0.0]
    });
    let cols = (0..w).map(|x| {
        let phi = column_phi(w, x);
        [phi.sin() as f32, phi.cos() as f32, 0.0, 0.0]
    });
    rows.chain(cols).collect()
}

/// φ of column x's texel centres, as `texel_direction`.
fn column_phi(w: u32, x: u32) -> f64 {
    ((x as f64 + 0.5) / w as f64 - 0.5) * std::f64::consts::TAU
}

/// The row prefix tables (`env_tables.glsl`): summed in f64, each entry
/// stored as its f32 rounding (high) and the f32 of what that rounding lost
/// (low); entry 0 of a row, whose sums are zero, carries the row's flag in
/// the low table.
fn row_tables(env: &EnvMap) -> (Vec<f32>, Vec<f32>) {
    let (w, h) = (env.width, env.height);
    let cols: Vec<(f64, f64)> = (0..w).map(|x| column_phi(w, x).sin_cos()).collect();
    let entries = ((w + 1) * h) as usize * ROW_ENTRY;
    let (mut high, mut low) = (Vec::with_capacity(entries), Vec::with_capacity(entries));
    for y in 0..h {
        let dw = crate::env::row_solid_angle(w, h, y);
        let texels: Vec<[f64; 3]> = (0..w)
            .map(|x| {
                let t = env.texel(x, y);
                [0, 1, 2].map(|c| t[c] as f64 * dw)
            })
            .collect();
        high.extend([0.0f32; ROW_ENTRY]);
        let mut flag = [0.0f32; ROW_ENTRY];
        flag[0] = if needs_low_parts(&texels) { 1.0 } else { 0.0 };
        low.extend(flag);
        let mut sum = [0.0f64; ROW_ENTRY];
        for (v, &(sin, cos)) in texels.iter().zip(&cols) {
            for c in 0..3 {
                sum[c] += v[c];
                sum[3 + c] += v[c] * sin;
                sum[6 + c] += v[c] * cos;
            }
            let rounded = sum.map(|v| v as f32);
            high.extend(rounded);
            low.extend((0..ROW_ENTRY).map(|i| (sum[i] - rounded[i] as f64) as f32));
        }
    }
    (high, low)
}

/// Whether a row's texels span more than `ENV_ROW_SPAN` in some channel
/// (light_extract.comp's `write_row` applies the same rule).
fn needs_low_parts(texels: &[[f64; 3]]) -> bool {
    (0..3).any(|c| {
        let (lo, hi) = texels.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), t| (lo.min(t[c]), hi.max(t[c])));
        hi > crate::shader_constants::ENV_ROW_SPAN as f64 * lo
    })
}

/// Both levels of the block table, coarse first: returns the table and the
/// coarse and fine block counts along x and y.
fn block_table(env: &EnvMap) -> (Vec<Block>, [u32; 4]) {
    let blocks = block_level(env, COARSE).into_iter().chain(block_level(env, FINE)).collect();
    (blocks, block_counts(env.width, env.height))
}

/// Coarse blocks along x and y, then fine blocks along x and y, of a
/// `w`×`h` map (edge blocks may be partial).
fn block_counts(w: u32, h: u32) -> [u32; 4] {
    [w.div_ceil(COARSE), h.div_ceil(COARSE), w.div_ceil(FINE), h.div_ceil(FINE)]
}

/// Per block of `size`² texels: Σ L dω l per channel (f64, stored f32), and
/// a cone around the block's texel centres.
fn block_level(env: &EnvMap, size: u32) -> Vec<Block> {
    let (w, h) = (env.width, env.height);
    let (bx, by) = (w.div_ceil(size), h.div_ceil(size));
    let mut out = Vec::with_capacity((bx * by) as usize);
    for j in 0..by {
        for i in 0..bx {
            let (mut d, mut axis) = ([DVec3::ZERO; 3], DVec3::ZERO);
            let texels: Vec<(u32, u32)> = (j * size..((j + 1) * size).min(h))
                .flat_map(|y| (i * size..((i + 1) * size).min(w)).map(move |x| (x, y)))
                .collect();
            for &(x, y) in &texels {
                let l = texel_direction(w, h, x, y);
                let t = env.texel(x, y);
                let dw = crate::env::row_solid_angle(w, h, y);
                for c in 0..3 {
                    d[c] += l * (t[c] as f64 * dw);
                }
                axis += l;
            }
            let axis = if axis.length() > 1e-12 { axis.normalize() } else { DVec3::Y };
            let min_cos = texels.iter().map(|&(x, y)| axis.dot(texel_direction(w, h, x, y))).fold(1.0f64, f64::min);
            // Sine of the covering angle, widened a little against rounding;
            // a block wider than a hemisphere always straddles (sine 2).
            let angle = min_cos.clamp(-1.0, 1.0).acos() + 1e-4;
            let sin_r = if angle >= std::f64::consts::FRAC_PI_2 { 2.0 } else { angle.sin() };
            let v = |x: DVec3| [x.x as f32, x.y as f32, x.z as f32, 0.0];
            out.push(Block {
                d_r: v(d[0]),
                d_g: v(d[1]),
                d_b: v(d[2]),
                cone: [axis.x as f32, axis.y as f32, axis.z as f32, sin_r as f32],
            });
        }
    }
    out
}
