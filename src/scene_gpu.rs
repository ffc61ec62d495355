//! The scene on the GPU: one vertex and one index buffer for all meshes,
//! an instance table (transform, normal matrix, base colour) and the draws.
//! Uploaded from a `Scene`, or a host engine's own vertex and index buffers
//! with an instance table made from its transforms (`HostGeometry`).

use crate::error::{Error, Result};
use crate::gpu::{upload_buffer, vk, Buffer, Gpu};
use crate::graph::{BufferId, FrameGraph, ImportState, ResourceKey};
use crate::scene::Aabb;
use crate::scene::Scene;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuInstance {
    pub model: [f32; 16],
    pub normal_matrix: [f32; 16],
    pub base_color: [f32; 4],
}
// Must match `struct Instance` in gbuffer.vert (std430).
const _: () = assert!(std::mem::size_of::<GpuInstance>() == 144);

impl GpuInstance {
    fn new(model: glam::Mat4, base_color: [f32; 4]) -> GpuInstance {
        GpuInstance {
            model: model.to_cols_array(),
            normal_matrix: model.inverse().transpose().to_cols_array(),
            base_color,
        }
    }
}

fn upload_instances(gpu: &Gpu, instances: &[GpuInstance]) -> Result<Buffer> {
    upload_buffer(
        gpu,
        ResourceKey::Instances.name(),
        bytemuck::cast_slice(instances),
        vk::BufferUsageFlags::STORAGE_BUFFER,
    )
}

#[derive(Clone, Copy, Debug)]
pub struct Draw {
    pub instance: u32,
    pub index_count: u32,
    pub first_index: u32,
    pub vertex_offset: i32,
    /// 0: the geometry's buffers; k: `SceneGpu::draw_buffers[k − 1]`.
    pub buffers: u32,
}

/// The scene buffers as frame-graph resources (imported once per frame,
/// shared by every pass that draws the scene).
#[derive(Clone, Copy, Debug)]
pub struct SceneResources {
    pub vertices: BufferId,
    pub indices: BufferId,
    pub instances: BufferId,
}

pub struct SceneGpu {
    pub vertices: Buffer,
    pub indices: Buffer,
    /// A host's draws' own vertex and index buffers (`HostDraw::buffers`),
    /// each pair once.
    pub draw_buffers: Vec<(Buffer, Buffer)>,
    pub instances: Buffer,
    /// What `instances` holds (or will, once `pending` is uploaded): each
    /// instance's transform as last set is its `model`.
    table: Vec<GpuInstance>,
    /// Each instance's object-space bounds (None: a host's, unknown).
    object_bounds: Vec<Option<Aabb>>,
    /// Instance of each entry of the geometry's own list (a scene's
    /// instances, a host's draws); None where it draws nothing.
    source_instance: Vec<Option<u32>>,
    /// The range of `table` not uploaded yet (`OcclusionCore::import_scene`).
    pub pending: Option<std::ops::Range<usize>>,
    pub draws: Vec<Draw>,
    pub triangles: usize,
    /// Bytes per vertex, where its position starts and how it is stored.
    pub vertex_stride: u32,
    pub position_offset: u32,
    pub position_format: PositionFormat,
    pub index_width: IndexWidth,
    /// World-space bounds of every drawn vertex.
    pub bounds: Aabb,
    /// The vertex and index buffers are a host's (written before, by anything).
    host_buffers: bool,
}

/// A host engine's geometry: its vertex and index buffers (kept alive and
/// unchanged for the core's lifetime) and what to draw from them.
#[derive(Clone, Debug)]
pub struct HostGeometry {
    /// VERTEX_BUFFER usage; each vertex `vertex_stride` bytes with its
    /// object-space position at `position_offset`, as `position_format` says.
    pub vertices: vk::Buffer,
    /// Size of `vertices` in bytes.
    pub vertex_bytes: u64,
    /// Bytes from one vertex to the next.
    pub vertex_stride: u32,
    /// Byte offset of the position within a vertex.
    pub position_offset: u32,
    /// How a vertex stores its position.
    pub position_format: PositionFormat,
    /// INDEX_BUFFER usage, `index_width` indices.
    pub indices: vk::Buffer,
    /// The indices' width.
    pub index_width: IndexWidth,
    /// Size of `indices` in bytes.
    pub index_bytes: u64,
    /// What is drawn, one instance per draw (`set_instance_transforms`
    /// moves them in this order).
    pub draws: Vec<HostDraw>,
    /// World-space bounds of the drawn geometry: the voxel grid encloses them.
    pub bounds: Aabb,
}

/// How a host's vertex stores its object-space position.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum PositionFormat {
    /// Three f32 (R32G32B32_SFLOAT).
    #[default]
    F32x3,
    /// Four f16, w unused (R16G16B16A16_SFLOAT).
    F16x4,
    /// Four snorm16 in −1..1, w unused (R16G16B16A16_SNORM): the draw's
    /// transform carries the mesh's scale (a quantized mesh's decode).
    Snorm16x4,
}

impl PositionFormat {
    /// The vertex attribute's format.
    pub fn format(self) -> vk::Format {
        match self {
            PositionFormat::F32x3 => vk::Format::R32G32B32_SFLOAT,
            PositionFormat::F16x4 => vk::Format::R16G16B16A16_SFLOAT,
            PositionFormat::Snorm16x4 => vk::Format::R16G16B16A16_SNORM,
        }
    }

    /// Bytes of one position.
    pub fn bytes(self) -> u32 {
        match self {
            PositionFormat::F32x3 => 12,
            PositionFormat::F16x4 | PositionFormat::Snorm16x4 => 8,
        }
    }
}

/// The width of a host's indices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum IndexWidth {
    /// 16-bit indices (UINT16).
    U16,
    /// 32-bit indices (UINT32).
    #[default]
    U32,
}

impl IndexWidth {
    /// The index type the draws bind.
    pub fn index_type(self) -> vk::IndexType {
        match self {
            IndexWidth::U16 => vk::IndexType::UINT16,
            IndexWidth::U32 => vk::IndexType::UINT32,
        }
    }

    /// Bytes of one index.
    pub fn bytes(self) -> u64 {
        match self {
            IndexWidth::U16 => 2,
            IndexWidth::U32 => 4,
        }
    }
}

/// One indexed draw of a host's geometry.
#[derive(Clone, Copy, Debug)]
pub struct HostDraw {
    /// Object → world.
    pub transform: glam::Mat4,
    /// The draw's first index in `HostGeometry::indices`.
    pub first_index: u32,
    /// Indices drawn (three per triangle).
    pub index_count: u32,
    /// Added to each index before the vertex is fetched.
    pub vertex_offset: i32,
    /// Object-space box of the draw's vertices (for a deformed mesh, of
    /// every shape it takes): a move or `mark_dirty` then re-voxelizes only
    /// the voxels it covered and covers. `None`: unknown, the whole grid.
    pub bounds: Option<Aabb>,
    /// The draw's own vertex and index buffers, in the geometry's layout
    /// and formats (`first_index` and `vertex_offset` then index them);
    /// `None`: `HostGeometry::vertices` and `indices`.
    pub buffers: Option<DrawBuffers>,
}

/// A host's vertex and index buffers for some of its draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DrawBuffers {
    /// VERTEX_BUFFER usage, `HostGeometry`'s vertex layout.
    pub vertices: vk::Buffer,
    /// Size of `vertices` in bytes.
    pub vertex_bytes: u64,
    /// INDEX_BUFFER usage, `HostGeometry::index_width` indices.
    pub indices: vk::Buffer,
    /// Size of `indices` in bytes.
    pub index_bytes: u64,
}

impl SceneGpu {
    /// The buffers as graph resources; `instances` is in `instances_state`
    /// (written by frames when instances move).
    pub fn import<'a>(&'a self, g: &mut FrameGraph<'a>, instances_state: ImportState) -> SceneResources {
        let host = self.geometry_state();
        SceneResources {
            vertices: g.import_buffer("vertices", &self.vertices, host.clone()),
            indices: g.import_buffer("indices", &self.indices, host),
            instances: g.import_buffer(ResourceKey::Instances.name(), &self.instances, instances_state),
        }
    }

    /// How the vertex and index buffers come into a frame: a host's were
    /// written before, by anything; the upload's are ready.
    pub fn geometry_state(&self) -> ImportState {
        if self.host_buffers {
            ImportState::External(vk::ImageLayout::UNDEFINED)
        } else {
            ImportState::Ready
        }
    }

    /// Entries of the geometry's own list (`set_transform` indexes them).
    pub fn source_len(&self) -> usize {
        self.source_instance.len()
    }

    /// The instance drawn for entry `source`, if it draws anything.
    pub fn instance_of(&self, source: usize) -> Option<usize> {
        self.source_instance.get(source).copied().flatten().map(|i| i as usize)
    }

    pub fn transform(&self, instance: usize) -> glam::Mat4 {
        glam::Mat4::from_cols_array(&self.table[instance].model)
    }

    /// World bounds of `instance` under `transform` (None: not known).
    pub fn world_bounds(&self, instance: usize, transform: glam::Mat4) -> Option<Aabb> {
        self.object_bounds[instance].map(|b| crate::voxel::region::transformed_bounds(&b, transform))
    }

    /// Appends a host's draw as a new entry and instance, growing the
    /// instance buffer when it is full (no frame may be in flight: the old
    /// buffer goes at once); the new entry's index.
    pub fn add_host_draw(&mut self, gpu: &Gpu, d: &HostDraw) -> Result<usize> {
        let index = self.source_instance.len();
        if !self.host_buffers {
            return Err(Error::Invalid("instances are added to a host's geometry (Geometry::Host) only".into()));
        }
        let known = self.draw_buffers.len();
        let index_bytes = self.index_width.bytes();
        let main = self.indices.size / index_bytes;
        let (buffers, capacity) = draw_buffers_of(&mut self.draw_buffers, gpu, d, main, index_bytes);
        if let Err(e) = check_host_draw(index, d, capacity) {
            self.draw_buffers.truncate(known);
            return Err(e);
        }
        let instance = self.table.len();
        self.table.push(GpuInstance::new(d.transform, [1.0; 4]));
        let bytes = (self.table.len() * std::mem::size_of::<GpuInstance>()) as u64;
        if bytes > self.instances.size {
            // Doubled, so adding n instances uploads O(n) in all.
            let mut grown = self.table.clone();
            grown.resize(self.table.len().max(2 * (self.instances.size as usize / 144)), self.table[0]);
            self.instances = upload_instances(gpu, &grown)?;
        }
        self.mark_pending(instance..instance + 1);
        self.object_bounds.push(d.bounds);
        self.source_instance.push(Some(instance as u32));
        self.draws.push(Draw {
            instance: instance as u32,
            index_count: d.index_count,
            first_index: d.first_index,
            vertex_offset: d.vertex_offset,
            buffers,
        });
        self.triangles += d.index_count as usize / 3;
        Ok(self.source_instance.len() - 1)
    }

    /// Takes entry `source`'s draw out (its instance slot stays, unused).
    pub fn remove(&mut self, source: usize) {
        let Some(i) = self.instance_of(source) else { return };
        self.source_instance[source] = None;
        let gone: usize = self.draws.iter().filter(|d| d.instance as usize == i).map(|d| d.index_count as usize).sum();
        self.draws.retain(|d| d.instance as usize != i);
        self.triangles -= gone / 3;
    }

    /// Moves `instance`; the next frame uploads it.
    pub fn set_transform(&mut self, instance: usize, transform: glam::Mat4) {
        self.table[instance] = GpuInstance::new(transform, self.table[instance].base_color);
        self.mark_pending(instance..instance + 1);
    }

    /// Adds `range` to what the next frame uploads (one range covering both).
    pub fn mark_pending(&mut self, range: std::ops::Range<usize>) {
        self.pending = Some(match self.pending.take() {
            Some(r) => r.start.min(range.start)..r.end.max(range.end),
            None => range,
        });
    }

    /// The bytes of `range` of the instance table, and their offset.
    pub fn table_bytes(&self, range: std::ops::Range<usize>) -> (u64, &[u8]) {
        let offset = (range.start * std::mem::size_of::<GpuInstance>()) as u64;
        (offset, bytemuck::cast_slice(&self.table[range]))
    }

    /// A host's buffers, with an instance table of its transforms.
    pub fn from_host(gpu: &Gpu, geometry: &HostGeometry) -> Result<SceneGpu> {
        let g = geometry;
        let position = g.position_format.bytes();
        if g.vertex_stride < position || g.position_offset > g.vertex_stride - position {
            return Err(Error::Invalid(format!(
                "HostGeometry: a {:?} position ({position} bytes) at offset {} does not fit a vertex of {} bytes",
                g.position_format, g.position_offset, g.vertex_stride
            )));
        }
        if !(g.bounds.min.is_finite() && g.bounds.max.is_finite()) || g.bounds.min.cmpgt(g.bounds.max).any() {
            return Err(Error::Invalid(format!("HostGeometry::bounds {:?} is not a box", g.bounds)));
        }
        let index_capacity = g.index_bytes / g.index_width.bytes();
        let mut draw_buffers = Vec::new();
        let mut instances: Vec<GpuInstance> = Vec::new();
        let mut draws = Vec::new();
        let mut source_instance = Vec::new();
        let mut triangles = 0;
        let mut object_bounds = Vec::new();
        for (i, d) in g.draws.iter().enumerate() {
            let (buffers, capacity) = draw_buffers_of(&mut draw_buffers, gpu, d, index_capacity, g.index_width.bytes());
            check_host_draw(i, d, capacity)?;
            if d.index_count == 0 {
                source_instance.push(None);
                continue;
            }
            object_bounds.push(d.bounds);
            source_instance.push(Some(instances.len() as u32));
            draws.push(Draw {
                instance: instances.len() as u32,
                index_count: d.index_count,
                first_index: d.first_index,
                vertex_offset: d.vertex_offset,
                buffers,
            });
            instances.push(GpuInstance::new(d.transform, [1.0; 4]));
            triangles += d.index_count as usize / 3;
        }
        Ok(SceneGpu {
            vertices: Buffer::external(gpu, "host vertices", g.vertices, g.vertex_bytes),
            indices: Buffer::external(gpu, "host indices", g.indices, g.index_bytes),
            draw_buffers,
            instances: upload_instances(gpu, &instances)?,
            object_bounds,
            table: instances,
            source_instance,
            pending: None,
            draws,
            triangles,
            vertex_stride: g.vertex_stride,
            position_offset: g.position_offset,
            position_format: g.position_format,
            index_width: g.index_width,
            bounds: g.bounds,
            host_buffers: true,
        })
    }

    pub fn upload(gpu: &Gpu, scene: &Scene) -> Result<SceneGpu> {
        let mut vertices: Vec<f32> = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        let mut ranges = Vec::new();
        for m in &scene.meshes {
            if m.normals.len() != m.positions.len() {
                return Err(Error::Invalid(format!(
                    "mesh {:?}: {} normals for {} positions",
                    m.name,
                    m.normals.len(),
                    m.positions.len()
                )));
            }
            let base_vertex = (vertices.len() / 6) as i32;
            let first_index = indices.len() as u32;
            for (p, n) in m.positions.iter().zip(&m.normals) {
                vertices.extend_from_slice(p);
                vertices.extend_from_slice(n);
            }
            indices.extend_from_slice(&m.indices);
            ranges.push((first_index, m.indices.len() as u32, base_vertex));
        }
        let mut instances = Vec::new();
        let mut draws = Vec::new();
        let mut object_bounds = Vec::new();
        let mut source_instance = Vec::new();
        let mut triangles = 0;
        // Once per mesh, not per instance: instances share meshes.
        let mesh_bounds: Vec<Aabb> =
            scene.meshes.iter().map(|m| Aabb::from_points(m.positions.iter().map(|p| glam::Vec3::from(*p)))).collect();
        for inst in &scene.instances {
            let Some(&(first_index, count, vertex_offset)) = ranges.get(inst.mesh) else {
                return Err(Error::Invalid(format!(
                    "instance {:?} names mesh {} of {}",
                    inst.name,
                    inst.mesh,
                    ranges.len()
                )));
            };
            if count == 0 {
                source_instance.push(None);
                continue;
            }
            source_instance.push(Some(instances.len() as u32));
            draws.push(Draw {
                instance: instances.len() as u32,
                index_count: count,
                first_index,
                vertex_offset,
                buffers: 0,
            });
            instances.push(GpuInstance::new(inst.transform, inst.base_color));
            object_bounds.push(Some(mesh_bounds[inst.mesh]));
            triangles += count as usize / 3;
        }
        let usage_v = vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER;
        let usage_i = vk::BufferUsageFlags::INDEX_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER;
        Ok(SceneGpu {
            vertices: upload_buffer(gpu, "vertices", bytemuck::cast_slice(&vertices), usage_v)?,
            draw_buffers: Vec::new(),
            indices: upload_buffer(gpu, "indices", bytemuck::cast_slice(&indices), usage_i)?,
            instances: upload_instances(gpu, &instances)?,
            table: instances,
            object_bounds,
            source_instance,
            pending: None,
            draws,
            triangles,
            vertex_stride: 24,
            position_offset: 0,
            position_format: PositionFormat::F32x3,
            index_width: IndexWidth::U32,
            bounds: scene.bounds(),
            host_buffers: false,
        })
    }
}

/// A host's draw `i` fits `index_capacity` indices, draws whole triangles,
/// has a finite transform and a box for bounds.
fn check_host_draw(i: usize, d: &HostDraw, index_capacity: u64) -> Result<()> {
    if d.first_index as u64 + d.index_count as u64 > index_capacity || !d.index_count.is_multiple_of(3) {
        return Err(Error::Invalid(format!(
            "HostGeometry draw {i}: indices {}..+{} in a buffer of {index_capacity} (and a multiple of 3)",
            d.first_index, d.index_count
        )));
    }
    if let Some(b) = d.bounds.filter(|b| !(b.min.is_finite() && b.max.is_finite()) || b.min.cmpgt(b.max).any()) {
        return Err(Error::Invalid(format!("HostGeometry draw {i}: bounds {b:?} is not a box")));
    }
    if !d.transform.is_finite() {
        return Err(Error::Invalid(format!("HostGeometry draw {i}: the transform is not finite")));
    }
    Ok(())
}

/// The buffers of draw `d` among `known` (its own, registered once per
/// pair, or the geometry's with `main` indices): the `Draw::buffers` index
/// and the indices it may read.
fn draw_buffers_of(
    known: &mut Vec<(Buffer, Buffer)>,
    gpu: &Gpu,
    d: &HostDraw,
    main: u64,
    index_bytes: u64,
) -> (u32, u64) {
    let Some(b) = d.buffers else { return (0, main) };
    let k = match known.iter().position(|(v, i)| v.raw == b.vertices && i.raw == b.indices) {
        Some(k) => k,
        None => {
            let n = known.len() + 1;
            known.push((
                Buffer::external(gpu, &format!("host vertices {n}"), b.vertices, b.vertex_bytes),
                Buffer::external(gpu, &format!("host indices {n}"), b.indices, b.index_bytes),
            ));
            n - 1
        }
    };
    (k as u32 + 1, b.index_bytes / index_bytes)
}
