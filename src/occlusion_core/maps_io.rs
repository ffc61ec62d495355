//! The sector maps as a host may keep them between runs: a content key of
//! everything they are a function of, a load that stands in for the
//! prefilter, and a readback once a frame made them. The CLI host keeps
//! them in a disk cache (`crate::app::sector_cache`); the core itself never
//! touches files.

use super::products::Product;
use super::OcclusionCore;
use crate::env::EnvMap;
use crate::error::{Error, Result};
use crate::gpu::{upload_image, vk, Buffer, MemoryLocation};
use crate::graph::{Access, FrameGraph, ResourceKey, Stage, SubState};
use crate::shader_source::Fnv1a;

/// Digest of a map's size and texels: the part of the key that identifies
/// the environment by content, not by name.
pub(crate) fn env_digest(env: &EnvMap) -> u64 {
    let mut h = Fnv1a::default();
    h.write(&env.width.to_le_bytes());
    h.write(&env.height.to_le_bytes());
    h.write(bytemuck::cast_slice(&env.texels));
    h.0
}

/// The graph's key of the maps image.
const MAPS: ResourceKey = ResourceKey::SectorMaps;

impl OcclusionCore {
    /// A key that changes whenever the sector maps would: the environment's
    /// texels and rotation, the lights cut out of it, the cone set and sector layout,
    /// the map size, the shader sources, the device and driver, and the
    /// build. None when the resolve reads the classic map instead.
    pub fn sector_maps_key(&self) -> Option<String> {
        self.environment.sector_maps.as_ref().filter(|m| m.in_use)?;
        let info = &self.gpu.info;
        let build = match crate::provenance::GIT_DIRTY {
            "false" => String::new(),
            // Uncommitted code: the commit says too little, the binary more.
            _ => std::env::current_exe()
                .and_then(std::fs::metadata)
                .map(|md| format!(" exe {} bytes {:?}", md.len(), md.modified().ok()))
                .unwrap_or_default(),
        };
        let text = format!(
            "dirocc {} {}{build}; shaders {}; device {} driver {} {}; cones {:?}; sectors {}; map {:?}; env {:016x}; rotation {:?}; lights {:?}",
            env!("CARGO_PKG_VERSION"),
            crate::provenance::GIT_COMMIT,
            self.shader_hash,
            info.name,
            info.driver_version,
            info.driver_info,
            self.sector_layout.sector_of_cone,
            self.sector_layout.sectors,
            self.settings.sector_map.0,
            self.environment.env_digest,
            self.environment_rotation().to_cols_array(),
            self.environment.lights,
        );
        let mut h = Fnv1a::default();
        h.write(text.as_bytes());
        Some(format!("{:016x}", h.0))
    }

    /// Texels (RGBA f32) of the sector maps: N tiles of the map size.
    pub fn sector_maps_texels(&self) -> Option<usize> {
        self.environment.sector_maps.as_ref().filter(|m| m.in_use)?;
        let [w, h] = self.settings.sector_map.0;
        Some((w * h) as usize * self.settings.sectors)
    }

    /// Stands the maps in for the prefilter: the next frames read these
    /// texels (as `read_sector_maps` returned them for the same key) and
    /// leave out `light_extract` and `env_sectors`, saying "loaded from
    /// `source`". No frame of this core may be in flight.
    pub fn load_sector_maps(&mut self, texels: &[[f32; 4]], source: &str) -> Result<()> {
        let want = self.sector_maps_texels();
        let m = self.environment.sector_maps.as_mut().filter(|m| m.in_use);
        let (Some(m), Some(want)) = (m, want) else {
            return Err(Error::Invalid("this core reads no sector maps".into()));
        };
        if texels.len() != want {
            return Err(Error::Invalid(format!("{source}: {} texels where the maps have {want}", texels.len())));
        }
        if let Some(bad) = texels.iter().position(|t| t.iter().any(|v| !v.is_finite() || *v < 0.0)) {
            return Err(Error::Invalid(format!("{source}: texel {bad} is {:?}", texels[bad])));
        }
        upload_image(&self.gpu, &m.image, bytemuck::cast_slice(texels))?;
        self.slots.states.set(MAPS, vec![SubState::READY]);
        m.loaded_from = Some(source.to_string());
        self.made.made_in(Product::SectorMaps, self.slots.frame_index);
        Ok(())
    }

    /// The maps a completed frame made: None where the resolve reads the
    /// classic map, or where no frame made them (a debug view that reads
    /// none, like `voxels`). A one-off copy; no frame may be in flight.
    pub fn read_sector_maps(&mut self) -> Result<Option<Vec<[f32; 4]>>> {
        let Some(texels) = self.sector_maps_texels() else { return Ok(None) };
        if self.made.fresh(Product::SectorMaps).is_none() {
            return Ok(None);
        }
        let m = self.environment.sector_maps.as_ref().expect("in use");
        let bytes = texels as u64 * 16;
        let usage = vk::BufferUsageFlags::TRANSFER_DST;
        let buffer = Buffer::new(&self.gpu, "sector maps readback", bytes, usage, MemoryLocation::GpuToCpu)?;
        let mut g = FrameGraph::new();
        let maps = g.carry_image(MAPS, &m.image, &self.slots.states);
        let copy = crate::passes::readback::Copy { image: maps, mip: 0, buffer: &buffer, name: buffer.name.clone() };
        let none = crate::graph::ResourceStates::default();
        crate::passes::readback::add(&mut g, &none, vec![copy]);
        g.release(maps, Access::Sampled(Stage::Compute));
        g.run_once(&self.gpu)?;
        // Back where the resolve reads it; the copy wrote nothing.
        self.slots.states.set(MAPS, vec![SubState::READY]);
        Ok(Some(bytemuck::cast_slice::<u8, [f32; 4]>(&buffer.read()?[..bytes as usize]).to_vec()))
    }
}
