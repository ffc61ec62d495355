//! Push-constant blocks: each pass's block is a named `#[repr(C)]` struct
//! declared with [`push_block!`](crate::push_block), which records its
//! fields' names, offsets and sizes; that layout is compared with the one
//! the shader's SPIR-V declares (`reflect::PushMember`) when the frame graph
//! is built, in every build, so a block that drifted from its shader is an
//! error naming the shader, the Rust type and both layouts, never garbage
//! constants on the device.

use super::reflect::PushMember;
use std::fmt::Write;

/// One field of a Rust push-constant block.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PushField {
    pub name: &'static str,
    pub offset: u32,
    pub size: u32,
}

/// A push-constant block whose layout the graph can check against a shader.
/// Implemented by [`push_block!`](crate::push_block); `()` is the empty block
/// of shaders without push constants.
pub trait PushBlock: bytemuck::Pod {
    /// The fields in declaration order (`#[repr(C)]`: offset order).
    const FIELDS: &'static [PushField];

    /// The type's name, for errors.
    fn type_name() -> &'static str {
        std::any::type_name::<Self>()
    }
}

impl PushBlock for () {
    const FIELDS: &'static [PushField] = &[];
}

/// Declares a `#[repr(C)]` push-constant struct (Pod) and its
/// [`PushBlock`](crate::gpu::PushBlock) layout. Field names should be the
/// shader block's member names (compared where the SPIR-V keeps them).
#[macro_export]
macro_rules! push_block {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $($(#[$fmeta:meta])* $fvis:vis $field:ident : $ty:ty),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[repr(C)]
        #[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
        $vis struct $name {
            $($(#[$fmeta])* $fvis $field: $ty),*
        }

        impl $crate::gpu::PushBlock for $name {
            const FIELDS: &'static [$crate::gpu::PushField] = &[$(
                $crate::gpu::PushField {
                    name: stringify!($field),
                    offset: std::mem::offset_of!($name, $field) as u32,
                    size: std::mem::size_of::<$ty>() as u32,
                }
            ),*];
        }
    };
}

fn rust_layout(fields: &[PushField], size: u32) -> String {
    let mut s = String::from("[");
    for (i, f) in fields.iter().enumerate() {
        let sep = if i == 0 { "" } else { ", " };
        let _ = write!(s, "{sep}{} @{}..{}", f.name, f.offset, f.offset + f.size);
    }
    let _ = write!(s, "] ({size} bytes)");
    s
}

fn shader_layout(members: &[PushMember], size: u32) -> String {
    let mut s = String::from("[");
    for (i, m) in members.iter().enumerate() {
        let sep = if i == 0 { "" } else { ", " };
        let name = if m.name.is_empty() { format!("member {i}") } else { m.name.clone() };
        let _ = write!(s, "{sep}{name} @{}..{}", m.offset, m.offset + m.size);
    }
    let _ = write!(s, "] ({size} bytes)");
    s
}

/// Compares a Rust block (`fields`, `size` bytes) with the shader's
/// (`members`, `shader_size` bytes): the same size, every shader member
/// starting and ending on Rust field boundaries, no Rust field across a
/// member boundary or outside every member (padding is `_`-named), and,
/// where the SPIR-V kept a member's name, the Rust field that is exactly
/// that member named alike. The error names the shader, the Rust type and
/// both layouts.
pub fn check_push_layout(
    shaders: &str,
    rust_type: &str,
    fields: &[PushField],
    size: u32,
    members: &[PushMember],
    shader_size: u32,
) -> Result<(), String> {
    let what = layout_mismatch(fields, size, members, shader_size);
    match what {
        None => Ok(()),
        Some(what) => Err(format!(
            "{shaders}: its push-constant block does not match {rust_type}: {what}; \
             the shader declares {}, {rust_type} is {}",
            shader_layout(members, shader_size),
            rust_layout(fields, size)
        )),
    }
}

fn layout_mismatch(fields: &[PushField], size: u32, members: &[PushMember], shader_size: u32) -> Option<String> {
    if size != shader_size {
        return Some(format!("{shader_size} bytes in the shader, {size} in Rust"));
    }
    for (i, m) in members.iter().enumerate() {
        let end = m.offset + m.size;
        let label = if m.name.is_empty() { format!("member {i}") } else { format!("member {i} `{}`", m.name) };
        if !fields.iter().any(|f| f.offset == m.offset) {
            return Some(format!("{label} starts at byte {}, where no Rust field starts", m.offset));
        }
        if !fields.iter().any(|f| f.offset + f.size == end) {
            return Some(format!("{label} ends at byte {end}, where no Rust field ends"));
        }
        let exact = fields.iter().find(|f| f.offset == m.offset && f.size == m.size);
        if let (Some(f), false) = (exact, m.name.is_empty()) {
            if f.name != m.name {
                return Some(format!("{label} is the Rust field `{}`", f.name));
            }
        }
    }
    for f in fields {
        let (start, end) = (f.offset, f.offset + f.size);
        let inside = members.iter().any(|m| m.offset <= start && end <= m.offset + m.size);
        if !inside && !f.name.starts_with('_') {
            return Some(format!("the Rust field `{}` (bytes {start}..{end}) is no part of one shader member", f.name));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::{check_push_layout, PushBlock};
    use crate::gpu::reflect::{reflect, PushMember};

    crate::push_block! {
        #[allow(dead_code)]
        /// `resolve.comp`'s block with `size` and `ray_direction` swapped:
        /// the same 128 bytes, the members at other offsets.
        struct Swapped {
            size: [u32; 4],
            ray_direction: [f32; 16],
            set: [u32; 4],
            order: [u32; 4],
            gbuffer: [u32; 4],
        }
    }

    crate::push_block! {
        #[allow(dead_code)]
        /// `resolve.comp`'s block as `passes::resolve` declares it.
        struct Right {
            ray_direction: [f32; 16],
            size: [u32; 4],
            set: [u32; 4],
            order: [u32; 4],
            gbuffer: [u32; 4],
        }
    }

    crate::push_block! {
        #[allow(dead_code)]
        /// The same block with its uvec4 members split into named scalars.
        struct Split {
            ray_direction: [f32; 16],
            width: u32,
            height: u32,
            quantity: u32,
            method: u32,
            set: [u32; 4],
            row_stride: u32,
            _pad: [u32; 3],
            gbuffer_flags: u32,
            normal_multiply: f32,
            normal_add: f32,
            _pad2: u32,
        }
    }

    fn resolve_block() -> (Vec<PushMember>, u32) {
        // The committed SPIR-V (crate::shaders is a layer above this one).
        let r = reflect(&crate::shader_source::committed_words("resolve.comp")).unwrap();
        (r.push_members, r.push_constant_size.unwrap())
    }

    fn check<P: PushBlock>(members: &[PushMember], size: u32) -> Result<(), String> {
        let rust = std::mem::size_of::<P>() as u32;
        check_push_layout("resolve.comp", P::type_name(), P::FIELDS, rust, members, size)
    }

    #[test]
    fn the_resolve_block_reflects_member_by_member() {
        let (members, size) = resolve_block();
        let layout: Vec<(u32, u32)> = members.iter().map(|m| (m.offset, m.size)).collect();
        assert_eq!(layout, [(0, 64), (64, 16), (80, 16), (96, 16), (112, 16)]);
        assert_eq!(size, 128);
        check::<Right>(&members, size).unwrap();
        check::<Split>(&members, size).unwrap();
    }

    /// Same size, other offsets: the size check alone let this through.
    #[test]
    fn a_wrong_layout_is_refused_naming_shader_type_and_both_layouts() {
        let (members, size) = resolve_block();
        let e = check::<Swapped>(&members, size).unwrap_err();
        for wanted in ["resolve.comp", "Swapped", "member 0 ends at byte 64", "@0..64", "size @0..16"] {
            assert!(e.contains(wanted), "lacks {wanted:?}: {e}");
        }
        let e = check::<()>(&members, size).unwrap_err();
        assert!(e.contains("128 bytes in the shader, 0 in Rust"), "{e}");
    }

    /// Where the SPIR-V keeps member names, they must be the Rust fields'.
    #[test]
    fn a_kept_member_name_is_compared() {
        let (mut members, size) = resolve_block();
        members[1].name = "size".into();
        check::<Right>(&members, size).unwrap();
        members[1].name = "extent".into();
        let e = check::<Right>(&members, size).unwrap_err();
        assert!(e.contains("member 1 `extent` is the Rust field `size`"), "{e}");
    }
}
