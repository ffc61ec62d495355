//! The scene on the GPU: one vertex and one index buffer for all meshes,
//! an instance table (transform, normal matrix, base colour) and the draws.

use crate::error::{Error, Result};
use crate::gpu::{upload_buffer, vk, Buffer, Gpu};
use crate::graph::{BufferId, FrameGraph, ImportState};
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

#[derive(Clone, Copy, Debug)]
pub struct Draw {
    pub instance: u32,
    pub index_count: u32,
    pub first_index: u32,
    pub vertex_offset: i32,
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
    pub instances: Buffer,
    pub draws: Vec<Draw>,
    pub triangles: usize,
}

impl SceneGpu {
    pub fn import<'a>(&'a self, g: &mut FrameGraph<'a>) -> SceneResources {
        SceneResources {
            vertices: g.import_buffer("vertices", &self.vertices, ImportState::Ready),
            indices: g.import_buffer("indices", &self.indices, ImportState::Ready),
            instances: g.import_buffer("instances", &self.instances, ImportState::Ready),
        }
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
        let mut triangles = 0;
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
                continue;
            }
            let normal_matrix = inst.transform.inverse().transpose();
            draws.push(Draw { instance: instances.len() as u32, index_count: count, first_index, vertex_offset });
            instances.push(GpuInstance {
                model: inst.transform.to_cols_array(),
                normal_matrix: normal_matrix.to_cols_array(),
                base_color: inst.base_color,
            });
            triangles += count as usize / 3;
        }
        let usage_v = vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER;
        let usage_i = vk::BufferUsageFlags::INDEX_BUFFER | vk::BufferUsageFlags::STORAGE_BUFFER;
        Ok(SceneGpu {
            vertices: upload_buffer(gpu, "vertices", bytemuck::cast_slice(&vertices), usage_v)?,
            indices: upload_buffer(gpu, "indices", bytemuck::cast_slice(&indices), usage_i)?,
            instances: upload_buffer(
                gpu,
                "instances",
                bytemuck::cast_slice(&instances),
                vk::BufferUsageFlags::STORAGE_BUFFER,
            )?,
            draws,
            triangles,
        })
    }
}
