//! The core's part of a frame graph: from a G-buffer (the host's or the
//! CLI's) to the resolved image, adding only the passes the frame needs and
//! listing the others with their reason.

use super::{DebugView, FrameSettings, OcclusionCore, Product, Voxels};
use crate::camera::View;
use crate::error::{Error, Result};
use crate::graph::{FrameGraph, ImageId, ImportState, PassKey, ResourceKey};
use crate::occlusion::{Method, TraceParams};
use crate::passes::cone_trace::{EmptySpace, TraceJob};
use crate::passes::gbuffer::GBuffer;
use crate::passes::resolve::{ResolveJob, ResolveView};
use crate::passes::screen::Screen;
use crate::passes::voxel_mips::Pyramid;
use crate::passes::voxelize::Level0;
use crate::scene_gpu::SceneResources;

/// One frame's settings, resolved against the core's: what its passes read.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FrameRequest {
    pub view: View,
    /// The frame's pixels and the allocation of its images.
    pub screen: Screen,
    pub settings: FrameSettings,
    /// `settings`' tracer parameters on the core's pyramid.
    pub trace: TraceParams,
    /// Full-resolution pixels per trace pixel, per axis.
    pub trace_factor: u32,
    /// Where the resolve writes (a host's output); `None`: a transient.
    pub target: Option<ImageId>,
    /// Whether the resolve adds the extracted lights (a host that shades
    /// them itself turns this off).
    pub shade_lights: bool,
}

/// What the frame's capture can copy back (one host buffer each).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum CaptureItem {
    /// Level k of the voxel image (isotropic: every level; anisotropic: 0).
    VoxelLevel(u32),
    /// Level k ≥ 1 of the anisotropic pyramid.
    DirectionalLevel(u32),
    Position,
    Normal,
    TracePosition,
    TraceNormal,
    TraceVisibility,
    Visibility,
    /// The light cones' empty distances (traced lights only).
    EmptyDistance,
}

/// What the resolve shades with: the G-buffer, the sector maps (or the
/// classic map), the environment and the full-resolution visibility.
struct Shading {
    gb: GBuffer,
    maps: ImageId,
    map_tiles: u32,
    env: ImageId,
    visibility: ImageId,
}

/// (item, image, mip) of everything a capture may copy.
pub(crate) type Captured = Vec<(CaptureItem, ImageId, u32)>;

pub(crate) struct FrameOutputs {
    /// The resolved image (or the voxel view).
    pub hdr: ImageId,
    /// The full-resolution visibility tiles the resolve read (a 1×1 image
    /// of ones when nothing is traced).
    pub visibility: ImageId,
    pub captured: Captured,
}

impl OcclusionCore {
    /// `settings` for a frame of `screen.size` pixels seen through `view`,
    /// resolved against the core's settings and checked.
    pub(crate) fn request(
        &self,
        settings: FrameSettings,
        view: View,
        screen: Screen,
        target: Option<ImageId>,
    ) -> Result<FrameRequest> {
        let r = FrameRequest {
            view,
            screen,
            settings,
            trace: settings.trace_params(self.settings.voxel_mips),
            trace_factor: settings.trace_factor()?,
            target,
            shade_lights: true,
        };
        self.check_request(&r)?;
        Ok(r)
    }

    fn check_request(&self, r: &FrameRequest) -> Result<()> {
        match r.settings.debug_view {
            Some(DebugView::Sector(i)) if i >= self.cone_table.sectors => {
                return Err(Error::Invalid(format!(
                    "--debug-view sector:{i}: the {} method traces {} sector(s)",
                    self.settings.method.name(),
                    self.cone_table.sectors
                )));
            }
            // What a view needs is built when the core is made
            // (`CoreSettings::with_view`).
            Some(DebugView::Voxels) if !self.settings.voxel_view => {
                return Err(Error::Invalid(
                    "--debug-view voxels: this core was made without the voxel view (CoreSettings::voxel_view)".into(),
                ));
            }
            Some(v) if v.reads_visibility() && !self.settings.traces() => {
                return Err(Error::Invalid(format!(
                    "--debug-view {v}: this core traces no cones (method none without CoreSettings::visibility_view)"
                )));
            }
            _ => {}
        }
        r.trace.validate().map_err(Error::Invalid)?;
        if !(r.view.view_proj.is_finite() && r.view.eye.is_finite()) {
            return Err(Error::Invalid("the view matrix and eye must be finite".into()));
        }
        Ok(())
    }

    /// Adds the frame's occlusion and resolve to `g`, reading the G-buffer `gb`.
    /// `scene`: the scene's buffers where the host imported them already
    /// (`import_scene`, for its own G-buffer pass).
    pub(crate) fn add_frame<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        gb: GBuffer,
        scene: Option<SceneResources>,
        r: &FrameRequest,
    ) -> Result<FrameOutputs> {
        let (env, irradiance) = self.add_environment(g);
        let (maps, map_tiles) = self.add_sector_maps(g, irradiance);
        let mut captured = vec![(CaptureItem::Position, gb.position, 0), (CaptureItem::Normal, gb.normal, 0)];
        let voxel_pyramid = self.add_voxels(g, scene, r, &mut captured);
        let visibility = self.add_visibility(g, gb, voxel_pyramid, r, &mut captured);
        let shading = Shading { gb, maps, map_tiles, env, visibility };
        let hdr = self.add_resolve(g, shading, voxel_pyramid, r);
        Ok(FrameOutputs { hdr, visibility, captured })
    }

    /// The environment and its classic irradiance map, made once per
    /// environment.
    fn add_environment<'a>(&'a self, g: &mut FrameGraph<'a>) -> (ImageId, ImageId) {
        let env = g.import_image("env", &self.environment.env.image, ImportState::Ready);
        let irradiance = g.carry_image(ResourceKey::IrradianceMap, &self.environment.irradiance, &self.slots.states);
        match self.made.fresh(Product::IrradianceMap) {
            Some(frame) => g.skip(PassKey::EnvIrradiance, format!("environment unchanged since frame {frame}")),
            None => self.env_irradiance.add(g, &self.environment.env.tables, &self.slots.states, irradiance),
        }
        (env, irradiance)
    }

    /// Level 0 of the voxel pyramid (voxelized, or brought up to date where
    /// instances moved) and the levels above it, each made only when what
    /// it depends on changed; None when no pass reads voxels.
    fn add_voxels<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        scene: Option<SceneResources>,
        r: &FrameRequest,
        captured: &mut Captured,
    ) -> Option<(&'a Voxels, Pyramid)> {
        let states = &self.slots.states;
        let Some(v) = &self.geometry.voxels else {
            g.skip(PassKey::Voxelize, "no pass reads voxels (method none and no voxel view)");
            return None;
        };
        let image = g.carry_image(ResourceKey::Voxels, &v.image, states);
        for k in 0..v.image.desc.mip_levels {
            captured.push((CaptureItem::VoxelLevel(k), image, k));
        }
        let coverage = g.carry_image(ResourceKey::VoxelCoverage, &v.coverage, states);
        let pyramid = match (&v.directional, self.voxel_depth(&r.trace)) {
            (Some(d), Some(depth)) => {
                let directional = g.carry_image(ResourceKey::VoxelDirectional, d, states);
                for k in 0..v.grid.mip_levels() {
                    captured.push((CaptureItem::DirectionalLevel(k), directional, k));
                }
                Pyramid::Anisotropic { voxels: image, coverage, directional, depth }
            }
            _ => Pyramid::Isotropic(image),
        };
        let voxelized = self.made.fresh(Product::Voxels);
        let changed = match voxelized {
            Some(frame) => {
                let why = match self.made.scene_version {
                    0 => format!("scene static since frame {frame}"),
                    _ => format!("nothing moved since frame {frame}"),
                };
                g.skip(PassKey::Voxelize, why);
                None
            }
            None => {
                let ids = scene.unwrap_or_else(|| self.import_scene(g));
                self.add_voxel_update(g, v, ids, Level0 { voxels: image, coverage })
            }
        };
        match (voxelized, self.made.fresh(Product::VoxelMips)) {
            (Some(_), Some(frame)) => {
                g.skip(PassKey::VoxelMips, format!("scene and voxel opacity unchanged since frame {frame}"))
            }
            // Only above the boxes that changed, when nothing else did.
            _ => v.mips.add(g, v.grid, pyramid, changed.as_deref().filter(|_| self.made.mips_follow_voxels())),
        }
        Some((v, pyramid))
    }

    /// The visibility at full resolution: traced at the trace resolution
    /// and upsampled, or 1 everywhere when nothing is traced.
    fn add_visibility<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        gb: GBuffer,
        voxel_pyramid: Option<(&'a Voxels, Pyramid)>,
        r: &FrameRequest,
        captured: &mut Captured,
    ) -> ImageId {
        let tracing = voxel_pyramid.and_then(|(v, pyramid)| v.tracing.as_ref().map(|t| (v, t, pyramid)));
        let Some((v, t, pyramid)) = tracing else {
            g.skip(PassKey::ConeTrace, "method none: nothing is occluded");
            return g.import_image("unit visibility", &self.unit_visibility, ImportState::Ready);
        };
        let inputs = t.downsample.add(g, gb, r.view.eye, r.screen, r.trace_factor);
        captured.push((CaptureItem::TracePosition, inputs.position, 0));
        captured.push((CaptureItem::TraceNormal, inputs.normal, 0));
        let empty_space = match (self.environment.light_table.count, self.made.fresh(Product::EmptySpace)) {
            (0, _) => EmptySpace::Keep("no light cone is traced".into()),
            (_, Some(frame)) => EmptySpace::Keep(format!("voxel pyramid unchanged since frame {frame}")),
            (_, None) => EmptySpace::Make,
        };
        let job = TraceJob {
            inputs,
            pyramid,
            grid: v.grid,
            cones: &self.cone_table,
            lights: &self.environment.light_table,
            params: r.trace,
            empty_space,
            states: &self.slots.states,
        };
        let traced = t.trace.add(g, job);
        let low = traced.visibility;
        if self.environment.light_table.count > 0 {
            captured.push((CaptureItem::EmptyDistance, traced.empty_distance, 0));
        }
        let tiles = self.visibility_tiles();
        let full = t.upsample.add(g, gb, inputs, low, tiles, r.view.eye, r.screen);
        captured.push((CaptureItem::TraceVisibility, low, 0));
        captured.push((CaptureItem::Visibility, full, 0));
        full
    }

    /// The resolved image (or the debug view the request asks for).
    fn add_resolve<'a>(
        &'a self,
        g: &mut FrameGraph<'a>,
        s: Shading,
        voxel_pyramid: Option<(&'a Voxels, Pyramid)>,
        r: &FrameRequest,
    ) -> ImageId {
        let view = match r.settings.debug_view {
            Some(DebugView::Ao) => ResolveView::Ao,
            Some(DebugView::Sector(i)) => ResolveView::Sector(i),
            Some(DebugView::BentNormal) => ResolveView::BentNormal,
            Some(DebugView::Lights) => ResolveView::Lights,
            Some(DebugView::Voxels) | None => ResolveView::Shaded,
        };
        let job = ResolveJob {
            gb: s.gb,
            maps: s.maps,
            map_tiles: s.map_tiles,
            env: s.env,
            visibility: s.visibility,
            lights: &self.environment.light_table,
            method: self.settings.method,
            view,
            view_of: r.view,
            world_from_map: self.environment_rotation(),
            screen: r.screen,
            quantity: r.settings.output_quantity,
            target: r.target,
            shade_lights: r.shade_lights,
        };
        let hdr = self.resolve.add(g, job);
        // Built only for the voxel view. The shaded image is then no longer
        // a sink: the graph culls the shading passes.
        if r.settings.debug_view == Some(DebugView::Voxels) {
            if let Some((v, debug, pyramid)) = voxel_pyramid.and_then(|(v, p)| v.debug.as_ref().map(|d| (v, d, p))) {
                return debug.add(g, pyramid, v.grid, r.settings.debug_level, r.view, r.screen.size);
            }
        }
        hdr
    }

    /// A 1×1 white albedo for hosts without one (their output is irradiance).
    pub(crate) fn unit_albedo<'a>(&'a self, g: &mut FrameGraph<'a>) -> ImageId {
        g.import_image("unit albedo", &self.unit_albedo, ImportState::Ready)
    }

    /// The irradiance maps the resolve reads and their tile count: the
    /// classic map for the baselines (and for multi with N = 1 and no
    /// lights), else the sector maps, prefiltered when the environment changed.
    fn add_sector_maps<'a>(&'a self, g: &mut FrameGraph<'a>, irradiance: ImageId) -> (ImageId, u32) {
        let method = self.settings.method;
        let states = &self.slots.states;
        if method == Method::Multi && self.environment.lights.is_empty() {
            g.skip(PassKey::LightExtract, self.environment.light_reason.clone());
        }
        let Some(m) = self.environment.sector_maps.as_ref().filter(|m| m.in_use) else {
            let reason = match method {
                Method::Multi => "N = 1 without lights: the one sector map is the classic map".to_string(),
                other => format!("method {}: the classic map only", Method::name(other)),
            };
            g.skip(PassKey::EnvSectors, reason);
            return (irradiance, 1);
        };
        let maps = g.carry_image(ResourceKey::SectorMaps, &m.image, states);
        match self.made.fresh(Product::SectorMaps) {
            Some(frame) => {
                let (why, cut) = match &m.loaded_from {
                    Some(source) => {
                        (format!("loaded from cache {source}"), "the sector maps were loaded from cache".to_string())
                    }
                    None => (
                        format!("environment and layout unchanged since frame {frame}"),
                        format!("environment unchanged since frame {frame}"),
                    ),
                };
                if m.residual.is_some() {
                    g.skip(PassKey::LightExtract, cut);
                }
                g.skip(PassKey::EnvSectors, why);
            }
            None => {
                // Both run in the frame that (re)makes the maps.
                let tables = match &m.residual {
                    Some(res) => {
                        m.cut.add(g, &self.environment.env.tables, res, states);
                        &res.tables
                    }
                    None => &self.environment.env.tables,
                };
                m.prefilter.add(g, tables, states, &self.cone_table, maps, self.settings.sector_map.0);
            }
        }
        (maps, self.cone_table.sectors)
    }
}
