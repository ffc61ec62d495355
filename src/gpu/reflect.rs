//! A small SPIR-V reflector: the descriptor bindings, push-constant size
//! and member layout,
//! compute workgroup size and workgroup (shared) memory a module declares,
//! read from its words, so that a
//! pipeline whose shader does not match the Rust side's layout is refused
//! with a clear error instead of misbehaving on the device.
//!
//! Pure parsing: no Vulkan calls, no `unsafe`. Malformed input is an `Err`,
//! never a panic (every read of the words is checked).

#![forbid(unsafe_code)]

use std::collections::btree_map::Entry;
use std::collections::{BTreeMap, HashMap};
use std::fmt;

/// The first word of every SPIR-V module.
const MAGIC: u32 = 0x0723_0203;
/// Words in the module header (magic, version, generator, bound, schema).
const HEADER_WORDS: usize = 5;
/// Deepest type nesting followed when sizing a type (a cycle in a malformed
/// module ends here instead of overflowing the stack).
const MAX_TYPE_DEPTH: u32 = 64;

/// Opcodes read (SPIR-V specification, §3.52 "Instructions").
mod op {
    pub const NAME: u32 = 5;
    pub const MEMBER_NAME: u32 = 6;
    pub const ENTRY_POINT: u32 = 15;
    pub const EXECUTION_MODE: u32 = 16;
    pub const TYPE_VOID: u32 = 19;
    pub const TYPE_BOOL: u32 = 20;
    pub const TYPE_INT: u32 = 21;
    pub const TYPE_FLOAT: u32 = 22;
    pub const TYPE_VECTOR: u32 = 23;
    pub const TYPE_MATRIX: u32 = 24;
    pub const TYPE_IMAGE: u32 = 25;
    pub const TYPE_SAMPLER: u32 = 26;
    pub const TYPE_SAMPLED_IMAGE: u32 = 27;
    pub const TYPE_ARRAY: u32 = 28;
    pub const TYPE_RUNTIME_ARRAY: u32 = 29;
    pub const TYPE_STRUCT: u32 = 30;
    pub const TYPE_POINTER: u32 = 32;
    pub const CONSTANT: u32 = 43;
    pub const CONSTANT_COMPOSITE: u32 = 44;
    pub const SPEC_CONSTANT: u32 = 50;
    pub const SPEC_CONSTANT_COMPOSITE: u32 = 51;
    pub const VARIABLE: u32 = 59;
    pub const DECORATE: u32 = 71;
    pub const MEMBER_DECORATE: u32 = 72;
    pub const EXECUTION_MODE_ID: u32 = 331;
}

/// Decorations read (§3.20).
mod decoration {
    pub const BLOCK: u32 = 2;
    pub const BUFFER_BLOCK: u32 = 3;
    pub const ROW_MAJOR: u32 = 4;
    pub const COL_MAJOR: u32 = 5;
    pub const ARRAY_STRIDE: u32 = 6;
    pub const MATRIX_STRIDE: u32 = 7;
    pub const BUILT_IN: u32 = 11;
    pub const BINDING: u32 = 33;
    pub const DESCRIPTOR_SET: u32 = 34;
    pub const OFFSET: u32 = 35;
}

/// Storage classes read (§3.7).
mod storage {
    pub const UNIFORM_CONSTANT: u32 = 0;
    pub const UNIFORM: u32 = 2;
    pub const WORKGROUP: u32 = 4;
    pub const PUSH_CONSTANT: u32 = 9;
    pub const STORAGE_BUFFER: u32 = 12;
    pub const PHYSICAL_STORAGE_BUFFER: u32 = 5349;
}

/// Execution modes read (§3.6).
const MODE_LOCAL_SIZE: u32 = 17;
const MODE_LOCAL_SIZE_ID: u32 = 38;
/// `BuiltIn WorkgroupSize` (§3.21): a constant decorated so overrides LocalSize.
const BUILT_IN_WORKGROUP_SIZE: u32 = 25;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DescriptorKind {
    CombinedImageSampler,
    StorageImage,
    UniformBuffer,
    StorageBuffer,
}

impl fmt::Display for DescriptorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            DescriptorKind::CombinedImageSampler => "combined image sampler",
            DescriptorKind::StorageImage => "storage image",
            DescriptorKind::UniformBuffer => "uniform buffer",
            DescriptorKind::StorageBuffer => "storage buffer",
        })
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageDim {
    D1,
    D2,
    D3,
    Cube,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReflectedBinding {
    pub set: u32,
    pub binding: u32,
    pub kind: DescriptorKind,
    /// The GLSL variable name (OpName of the variable; for blocks whose
    /// variable is unnamed, the block type's name), "" if stripped.
    pub name: String,
    /// Images only.
    pub dim: Option<ImageDim>,
    /// Descriptor count (1 unless an array; 0 for a runtime-sized array).
    pub count: u32,
}

/// One member of the push-constant block, as the shader lays it out.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PushMember {
    /// OpMemberName, "" if stripped (optimized SPIR-V).
    pub name: String,
    /// The member's Offset decoration.
    pub offset: u32,
    /// Bytes of the member's type (with its array and matrix strides).
    pub size: u32,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Reflection {
    /// Sorted by (set, binding); one entry per (set, binding).
    pub bindings: Vec<ReflectedBinding>,
    /// Bytes of the push-constant block: max over members of (Offset
    /// decoration + size of the member type), None if the shader has no push
    /// constants.
    pub push_constant_size: Option<u32>,
    /// The push-constant block's members, by offset (empty without one).
    pub push_members: Vec<PushMember>,
    /// LocalSize execution mode of a compute shader (OpExecutionMode
    /// LocalSize, or LocalSizeId with OpConstant operands; a constant
    /// decorated BuiltIn WorkgroupSize takes precedence, as the SPIR-V
    /// specification says), None otherwise.
    pub local_size: Option<[u32; 3]>,
    /// Bytes of the module's Workgroup variables (GLSL `shared`), packed
    /// without padding (booleans as 4 bytes): what a device's
    /// maxComputeSharedMemorySize must hold. Drivers may pad; this is the
    /// least any can need.
    pub workgroup_bytes: u32,
    /// The execution model of the (first) entry point: 0 vertex, 3 geometry,
    /// 4 fragment, 5 GLCompute (SPIR-V ExecutionModel numbers).
    pub execution_model: u32,
}

/// Reflects one SPIR-V module (its first entry point).
pub fn reflect(words: &[u32]) -> Result<Reflection, String> {
    Module::parse(words)?.reflection()
}

/// Union of several stages' reflections (a graphics pipeline): bindings
/// merged by (set, binding); the same (set, binding) with different kinds
/// (or image dimensions) is an Err naming both; the count is the largest;
/// push size = max; local_size None; the execution model is the first
/// stage's.
pub fn merge(stages: &[Reflection]) -> Result<Reflection, String> {
    let first = stages.first().ok_or("merge: no stages to merge")?;
    let mut bindings = BTreeMap::new();
    for stage in stages {
        let stage_name = model_name(stage.execution_model);
        for b in &stage.bindings {
            add_binding(&mut bindings, b.clone(), &stage_name)?;
        }
    }
    Ok(Reflection {
        bindings: bindings.into_values().map(|(b, _)| b).collect(),
        push_constant_size: stages.iter().filter_map(|s| s.push_constant_size).max(),
        push_members: merge_push_members(stages)?,
        local_size: None,
        workgroup_bytes: stages.iter().map(|s| s.workgroup_bytes).max().unwrap_or(0),
        execution_model: first.execution_model,
    })
}

/// The push-constant block of a pipeline's stages: every stage's members
/// (each stage may declare only those it reads), named where any stage kept
/// a member's name; two stages that lay out a member at the same offset
/// with different sizes are an Err.
fn merge_push_members(stages: &[Reflection]) -> Result<Vec<PushMember>, String> {
    let mut members: Vec<PushMember> = Vec::new();
    for stage in stages {
        for m in &stage.push_members {
            match members.iter_mut().find(|w| w.offset == m.offset) {
                None => members.push(m.clone()),
                Some(w) if w.size != m.size => {
                    return Err(format!(
                    "push constants: the {} stage has a {}-byte member at offset {}, an earlier stage a {}-byte one",
                    model_name(stage.execution_model),
                    m.size,
                    m.offset,
                    w.size
                ))
                }
                Some(w) if w.name.is_empty() => w.name = m.name.clone(),
                Some(_) => {}
            }
        }
    }
    members.sort_by_key(|m| m.offset);
    Ok(members)
}

/// A readable name for an ExecutionModel number, for error messages.
fn model_name(model: u32) -> String {
    match model {
        0 => "vertex".into(),
        1 => "tessellation control".into(),
        2 => "tessellation evaluation".into(),
        3 => "geometry".into(),
        4 => "fragment".into(),
        5 => "compute".into(),
        m => format!("execution model {m}"),
    }
}

/// Inserts `b` (from `origin`, a stage name or "") into `map`, merging it with
/// an entry already at its (set, binding).
fn add_binding(
    map: &mut BTreeMap<(u32, u32), (ReflectedBinding, String)>,
    b: ReflectedBinding,
    origin: &str,
) -> Result<(), String> {
    match map.entry((b.set, b.binding)) {
        Entry::Vacant(v) => {
            v.insert((b, origin.to_string()));
        }
        Entry::Occupied(mut o) => {
            let (old, old_origin) = o.get_mut();
            if old.kind != b.kind || old.dim != b.dim {
                let describe = |x: &ReflectedBinding, from: &str| {
                    let dim = x.dim.map(|d| format!(" ({d:?})")).unwrap_or_default();
                    let from = if from.is_empty() { String::new() } else { format!(" in the {from} stage") };
                    // Optimized SPIR-V has no names: then only the kind.
                    let name = if x.name.is_empty() { String::new() } else { format!("`{}` is ", x.name) };
                    format!("{name}a {}{dim}{from}", x.kind)
                };
                return Err(format!(
                    "set {} binding {}: {} but {}",
                    b.set,
                    b.binding,
                    describe(old, old_origin),
                    describe(&b, origin)
                ));
            }
            old.count = old.count.max(b.count);
            if old.name.is_empty() {
                old.name = b.name;
            }
        }
    }
    Ok(())
}

/// A type declaration, as far as reflection needs it.
#[derive(Clone, Debug)]
enum Type {
    Bool,
    Int {
        width: u32,
    },
    Float {
        width: u32,
    },
    Vector {
        component: u32,
        count: u32,
    },
    Matrix {
        column: u32,
        columns: u32,
    },
    Image {
        dim: u32,
        sampled: u32,
    },
    Sampler,
    SampledImage {
        image: u32,
    },
    Array {
        element: u32,
        length: u32,
    },
    RuntimeArray {
        element: u32,
    },
    Struct {
        members: Vec<u32>,
    },
    Pointer {
        storage: u32,
        pointee: u32,
    },
    /// Any other type instruction (void, function, acceleration structure, …).
    Other {
        opcode: u32,
    },
}

#[derive(Clone, Debug, Default)]
struct Decorations {
    binding: Option<u32>,
    set: Option<u32>,
    block: bool,
    buffer_block: bool,
    array_stride: Option<u32>,
    built_in: Option<u32>,
}

#[derive(Clone, Copy, Debug, Default)]
struct MemberDecorations {
    offset: Option<u32>,
    matrix_stride: Option<u32>,
    row_major: bool,
}

/// The layout a matrix inherits from the struct member that holds it
/// (directly or through arrays).
#[derive(Clone, Copy, Debug, Default)]
struct MatrixLayout {
    stride: Option<u32>,
    row_major: bool,
}

#[derive(Clone, Copy, Debug)]
struct Variable {
    id: u32,
    ty: u32,
    storage: u32,
}

/// One instruction: its opcode, the word it starts at (for messages) and its
/// operands (the words after the first).
struct Inst<'a> {
    opcode: u32,
    at: usize,
    ops: &'a [u32],
}

impl Inst<'_> {
    fn word(&self, i: usize) -> Result<u32, String> {
        self.ops.get(i).copied().ok_or_else(|| {
            format!(
                "SPIR-V word {}: opcode {} has {} operand words, expected more",
                self.at,
                self.opcode,
                self.ops.len()
            )
        })
    }

    fn rest(&self, from: usize) -> &[u32] {
        self.ops.get(from..).unwrap_or(&[])
    }
}

/// Decodes a SPIR-V literal string: UTF-8 bytes packed little-endian into
/// words, NUL-terminated.
fn literal_string(words: &[u32]) -> String {
    let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).take_while(|&b| b != 0).collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// What one pass over the module collects.
#[derive(Default)]
struct Module {
    names: HashMap<u32, String>,
    /// OpMemberName: (struct type, member) → name.
    member_names: HashMap<(u32, u32), String>,
    types: HashMap<u32, Type>,
    /// Scalar constants (OpConstant and OpSpecConstant defaults), up to 64 bits.
    constants: HashMap<u32, u64>,
    /// Composite constants' constituents.
    composites: HashMap<u32, Vec<u32>>,
    decorations: HashMap<u32, Decorations>,
    members: HashMap<(u32, u32), MemberDecorations>,
    variables: Vec<Variable>,
    /// (execution model, entry point id), in module order.
    entry_points: Vec<(u32, u32)>,
    /// (entry point id, mode, operands, operands are ids).
    modes: Vec<(u32, u32, Vec<u32>, bool)>,
}

impl Module {
    fn parse(words: &[u32]) -> Result<Module, String> {
        if words.len() < HEADER_WORDS {
            return Err(format!("SPIR-V: {} words, shorter than the {HEADER_WORDS}-word header", words.len()));
        }
        match words.first().copied() {
            Some(MAGIC) => {}
            Some(m) if m == MAGIC.swap_bytes() => {
                return Err("SPIR-V: magic number is byte-swapped (module in the other endianness)".into())
            }
            Some(m) => return Err(format!("SPIR-V: bad magic number {m:#010x} (expected {MAGIC:#010x})")),
            None => return Err("SPIR-V: empty module".into()),
        }
        let mut module = Module::default();
        let mut at = HEADER_WORDS;
        while let Some(&first) = words.get(at) {
            let count = (first >> 16) as usize;
            let opcode = first & 0xffff;
            if count == 0 {
                return Err(format!("SPIR-V word {at}: instruction (opcode {opcode}) with word count 0"));
            }
            let ops = at
                .checked_add(count)
                .and_then(|end| words.get(at + 1..end))
                .ok_or_else(|| {
                    format!(
                        "SPIR-V word {at}: instruction (opcode {opcode}) of {count} words truncated: the module ends after {} words",
                        words.len()
                    )
                })?;
            module.add(&Inst { opcode, at, ops })?;
            at += count;
        }
        Ok(module)
    }

    fn add(&mut self, i: &Inst) -> Result<(), String> {
        match i.opcode {
            op::NAME => {
                self.names.insert(i.word(0)?, literal_string(i.rest(1)));
            }
            op::MEMBER_NAME => {
                self.member_names.insert((i.word(0)?, i.word(1)?), literal_string(i.rest(2)));
            }
            op::ENTRY_POINT => self.entry_points.push((i.word(0)?, i.word(1)?)),
            op::EXECUTION_MODE | op::EXECUTION_MODE_ID => {
                self.modes.push((i.word(0)?, i.word(1)?, i.rest(2).to_vec(), i.opcode == op::EXECUTION_MODE_ID))
            }
            op::TYPE_BOOL => self.add_type(i, Type::Bool)?,
            op::TYPE_INT => self.add_type(i, Type::Int { width: i.word(1)? })?,
            op::TYPE_FLOAT => self.add_type(i, Type::Float { width: i.word(1)? })?,
            op::TYPE_VECTOR => self.add_type(i, Type::Vector { component: i.word(1)?, count: i.word(2)? })?,
            op::TYPE_MATRIX => self.add_type(i, Type::Matrix { column: i.word(1)?, columns: i.word(2)? })?,
            // OpTypeImage: result, sampled type, Dim, Depth, Arrayed, MS, Sampled, format.
            op::TYPE_IMAGE => self.add_type(i, Type::Image { dim: i.word(2)?, sampled: i.word(6)? })?,
            op::TYPE_SAMPLER => self.add_type(i, Type::Sampler)?,
            op::TYPE_SAMPLED_IMAGE => self.add_type(i, Type::SampledImage { image: i.word(1)? })?,
            op::TYPE_ARRAY => self.add_type(i, Type::Array { element: i.word(1)?, length: i.word(2)? })?,
            op::TYPE_RUNTIME_ARRAY => self.add_type(i, Type::RuntimeArray { element: i.word(1)? })?,
            op::TYPE_STRUCT => self.add_type(i, Type::Struct { members: i.rest(1).to_vec() })?,
            op::TYPE_POINTER => self.add_type(i, Type::Pointer { storage: i.word(1)?, pointee: i.word(2)? })?,
            // Remaining type declarations (void, function, opaque and ray
            // tracing types): known ids, no reflection of their own.
            // (OpTypeVoid, OpTypeOpaque, OpTypeFunction … OpTypePipe,
            // OpTypeRayQueryKHR, OpTypeAccelerationStructureKHR.)
            op::TYPE_VOID | 31 | 33..=38 | 4472 | 5341 => self.add_type(i, Type::Other { opcode: i.opcode })?,
            op::CONSTANT | op::SPEC_CONSTANT => {
                let low = u64::from(i.word(2)?);
                let high = u64::from(i.ops.get(3).copied().unwrap_or(0));
                self.constants.insert(i.word(1)?, low | high << 32);
            }
            op::CONSTANT_COMPOSITE | op::SPEC_CONSTANT_COMPOSITE => {
                self.composites.insert(i.word(1)?, i.rest(2).to_vec());
            }
            op::VARIABLE => self.variables.push(Variable { ty: i.word(0)?, id: i.word(1)?, storage: i.word(2)? }),
            op::DECORATE => {
                let d = self.decorations.entry(i.word(0)?).or_default();
                match i.word(1)? {
                    decoration::BINDING => d.binding = Some(i.word(2)?),
                    decoration::DESCRIPTOR_SET => d.set = Some(i.word(2)?),
                    decoration::BLOCK => d.block = true,
                    decoration::BUFFER_BLOCK => d.buffer_block = true,
                    decoration::ARRAY_STRIDE => d.array_stride = Some(i.word(2)?),
                    decoration::BUILT_IN => d.built_in = Some(i.word(2)?),
                    _ => {}
                }
            }
            op::MEMBER_DECORATE => {
                let m = self.members.entry((i.word(0)?, i.word(1)?)).or_default();
                match i.word(2)? {
                    decoration::OFFSET => m.offset = Some(i.word(3)?),
                    decoration::MATRIX_STRIDE => m.matrix_stride = Some(i.word(3)?),
                    decoration::ROW_MAJOR => m.row_major = true,
                    decoration::COL_MAJOR => m.row_major = false,
                    _ => {}
                }
            }
            _ => {}
        }
        Ok(())
    }

    fn add_type(&mut self, i: &Inst, ty: Type) -> Result<(), String> {
        let id = i.word(0)?;
        if self.types.insert(id, ty).is_some() {
            return Err(format!("SPIR-V word {}: type id %{id} declared twice", i.at));
        }
        Ok(())
    }

    fn ty(&self, id: u32) -> Result<&Type, String> {
        self.types.get(&id).ok_or_else(|| format!("unknown type id %{id}"))
    }

    fn decorations(&self, id: u32) -> Decorations {
        self.decorations.get(&id).cloned().unwrap_or_default()
    }

    fn name(&self, id: u32) -> &str {
        self.names.get(&id).map(String::as_str).unwrap_or("")
    }

    /// A variable for messages: `name` (%id).
    fn describe(&self, id: u32) -> String {
        format!("`{}` (%{id})", self.name(id))
    }

    /// The value of a 32-bit integer constant (or a spec constant's default).
    fn constant_u32(&self, id: u32) -> Result<u32, String> {
        let value = *self.constants.get(&id).ok_or_else(|| format!("%{id} is not a scalar constant"))?;
        u32::try_from(value).map_err(|_| format!("constant %{id} = {value} does not fit 32 bits"))
    }

    fn reflection(&self) -> Result<Reflection, String> {
        let &(execution_model, entry) = self.entry_points.first().ok_or("SPIR-V: the module has no OpEntryPoint")?;
        let mut bindings = BTreeMap::new();
        let mut push_constant_size: Option<u32> = None;
        let mut push_members = Vec::new();
        let mut workgroup_bytes = 0u32;
        for v in &self.variables {
            match v.storage {
                storage::UNIFORM_CONSTANT | storage::UNIFORM | storage::STORAGE_BUFFER => {
                    if let Some(b) = self.binding(v)? {
                        add_binding(&mut bindings, b, "")?;
                    }
                }
                storage::PUSH_CONSTANT => {
                    let pointee = self.pointee(v)?;
                    let size = self
                        .size_of(pointee, MatrixLayout::default(), 0)
                        .map_err(|e| format!("push constants {}: {e}", self.describe(v.id)))?;
                    if push_constant_size.is_some() {
                        return Err(format!("push constants {}: a second push-constant block", self.describe(v.id)));
                    }
                    push_constant_size = Some(size);
                    push_members =
                        self.members_of(pointee).map_err(|e| format!("push constants {}: {e}", self.describe(v.id)))?;
                }
                storage::WORKGROUP => {
                    let size = self
                        .packed_size_of(self.pointee(v)?, 0)
                        .map_err(|e| format!("shared variable {}: {e}", self.describe(v.id)))?;
                    workgroup_bytes =
                        workgroup_bytes.checked_add(size).ok_or("shared variables: size overflows 32 bits")?;
                }
                _ => {}
            }
        }
        Ok(Reflection {
            bindings: bindings.into_values().map(|(b, _)| b).collect(),
            push_constant_size,
            push_members,
            local_size: self.local_size(entry)?,
            workgroup_bytes,
            execution_model,
        })
    }

    /// Bytes a type occupies packed without padding (no layout
    /// decorations: Workgroup memory has none).
    fn packed_size_of(&self, id: u32, depth: u32) -> Result<u32, String> {
        if depth > MAX_TYPE_DEPTH {
            return Err(format!("type %{id}: nested deeper than {MAX_TYPE_DEPTH} (a cycle?)"));
        }
        let overflow = || format!("type %{id}: size overflows 32 bits");
        match self.ty(id)? {
            Type::Bool => Ok(4),
            Type::Int { .. } | Type::Float { .. } => self.size_of(id, MatrixLayout::default(), depth),
            Type::Vector { component, count } => {
                self.packed_size_of(*component, depth + 1)?.checked_mul(*count).ok_or_else(overflow)
            }
            Type::Matrix { column, columns } => {
                self.packed_size_of(*column, depth + 1)?.checked_mul(*columns).ok_or_else(overflow)
            }
            Type::Array { element, length } => {
                let n = self.constant_u32(*length).map_err(|e| format!("type %{id}: array length: {e}"))?;
                n.checked_mul(self.packed_size_of(*element, depth + 1)?).ok_or_else(overflow)
            }
            Type::Struct { members } => members
                .iter()
                .try_fold(0u32, |sum, &m| sum.checked_add(self.packed_size_of(m, depth + 1)?).ok_or_else(overflow)),
            t => Err(format!("type %{id} has no size in shared memory ({t:?})")),
        }
    }

    /// The type a variable's pointer type points to.
    fn pointee(&self, v: &Variable) -> Result<u32, String> {
        match self.ty(v.ty).map_err(|e| format!("variable {}: {e}", self.describe(v.id)))? {
            Type::Pointer { pointee, .. } => Ok(*pointee),
            t => Err(format!("variable {}: type %{} is not a pointer ({t:?})", self.describe(v.id), v.ty)),
        }
    }

    /// The descriptor a resource variable declares; None for a
    /// UniformConstant variable that is no descriptor (none in Vulkan GLSL).
    fn binding(&self, v: &Variable) -> Result<Option<ReflectedBinding>, String> {
        let what = || format!("variable {}", self.describe(v.id));
        let mut ty = self.pointee(v)?;
        // Arrays of descriptors: count = product of the lengths, 0 if runtime-sized.
        let mut count: u32 = 1;
        for _ in 0..MAX_TYPE_DEPTH {
            match self.ty(ty).map_err(|e| format!("{}: {e}", what()))? {
                Type::Array { element, length } => {
                    let n = self.constant_u32(*length).map_err(|e| format!("{}: array length: {e}", what()))?;
                    count = count.checked_mul(n).ok_or_else(|| format!("{}: descriptor count overflows", what()))?;
                    ty = *element;
                }
                Type::RuntimeArray { element } => {
                    count = 0;
                    ty = *element;
                }
                _ => break,
            }
        }
        let t = self.ty(ty).map_err(|e| format!("{}: {e}", what()))?;
        let decorations = self.decorations(ty);
        let (kind, dim, block) = match (v.storage, t) {
            (storage::UNIFORM_CONSTANT, Type::SampledImage { image }) => match self.ty(*image) {
                Ok(Type::Image { dim, .. }) => (DescriptorKind::CombinedImageSampler, Some(self.dim(*dim, v)?), false),
                _ => return Err(format!("{}: sampled image %{ty} of an unknown image type %{image}", what())),
            },
            (storage::UNIFORM_CONSTANT, Type::Image { dim, sampled: 2 }) => {
                (DescriptorKind::StorageImage, Some(self.dim(*dim, v)?), false)
            }
            (storage::UNIFORM_CONSTANT, Type::Image { .. }) => {
                return Err(format!("{}: a separate (sampled) image is not a supported descriptor", what()))
            }
            (storage::UNIFORM_CONSTANT, Type::Sampler) => {
                return Err(format!("{}: a separate sampler is not a supported descriptor", what()))
            }
            (storage::UNIFORM_CONSTANT, Type::Other { opcode }) => {
                return Err(format!("{}: a type of opcode {opcode} is not a supported descriptor", what()))
            }
            (storage::UNIFORM_CONSTANT, _) => return Ok(None),
            (storage::UNIFORM, Type::Struct { .. }) if decorations.block => (DescriptorKind::UniformBuffer, None, true),
            (storage::UNIFORM, Type::Struct { .. }) if decorations.buffer_block => {
                (DescriptorKind::StorageBuffer, None, true)
            }
            (storage::UNIFORM, _) => {
                return Err(format!("{}: a Uniform variable whose type is no Block or BufferBlock struct", what()))
            }
            (_, Type::Struct { .. }) => (DescriptorKind::StorageBuffer, None, true),
            _ => return Err(format!("{}: a StorageBuffer variable whose type is no struct", what())),
        };
        let var = self.decorations(v.id);
        let (Some(set), Some(binding)) = (var.set, var.binding) else {
            return Err(format!("{}: a {kind} without DescriptorSet and Binding decorations", what()));
        };
        let mut name = self.name(v.id).to_string();
        if name.is_empty() && block {
            name = self.name(ty).to_string();
        }
        Ok(Some(ReflectedBinding { set, binding, kind, name, dim, count }))
    }

    fn dim(&self, dim: u32, v: &Variable) -> Result<ImageDim, String> {
        match dim {
            0 => Ok(ImageDim::D1),
            1 => Ok(ImageDim::D2),
            2 => Ok(ImageDim::D3),
            3 => Ok(ImageDim::Cube),
            4 => Err(format!("variable {}: rectangle images are not supported", self.describe(v.id))),
            5 => Err(format!("variable {}: texel buffers are not supported", self.describe(v.id))),
            6 => Err(format!("variable {}: input attachments are not supported", self.describe(v.id))),
            d => Err(format!("variable {}: unknown image Dim {d}", self.describe(v.id))),
        }
    }

    /// Bytes a type occupies in an explicitly laid-out block.
    fn size_of(&self, id: u32, matrix: MatrixLayout, depth: u32) -> Result<u32, String> {
        if depth > MAX_TYPE_DEPTH {
            return Err(format!("type %{id}: nested deeper than {MAX_TYPE_DEPTH} (a cycle?)"));
        }
        let overflow = || format!("type %{id}: size overflows 32 bits");
        match self.ty(id)? {
            Type::Int { width } | Type::Float { width } => {
                if width % 8 != 0 || *width == 0 {
                    return Err(format!("type %{id}: scalar width of {width} bits"));
                }
                Ok(width / 8)
            }
            Type::Vector { component, count } => {
                self.size_of(*component, matrix, depth + 1)?.checked_mul(*count).ok_or_else(overflow)
            }
            Type::Matrix { column, columns } => {
                let (rows, scalar) = match self.ty(*column)? {
                    Type::Vector { component, count } => (*count, self.size_of(*component, matrix, depth + 1)?),
                    t => return Err(format!("type %{id}: matrix column %{column} is not a vector ({t:?})")),
                };
                // The stride separates columns, or rows if row-major; the
                // last vector is counted whole.
                let (vectors, vector_len) = if matrix.row_major { (rows, *columns) } else { (*columns, rows) };
                let stride = match matrix.stride {
                    Some(s) => s,
                    None => scalar.checked_mul(vector_len).ok_or_else(overflow)?,
                };
                vectors.checked_mul(stride).ok_or_else(overflow)
            }
            Type::Array { element, length } => {
                let n = self.constant_u32(*length).map_err(|e| format!("type %{id}: array length: {e}"))?;
                let stride = match self.decorations.get(&id).and_then(|d| d.array_stride) {
                    Some(s) => s,
                    None => self.size_of(*element, matrix, depth + 1)?,
                };
                n.checked_mul(stride).ok_or_else(overflow)
            }
            Type::Struct { members } => {
                let mut size = 0u32;
                for (index, &member) in members.iter().enumerate() {
                    let index = u32::try_from(index).map_err(|_| overflow())?;
                    let d = self.members.get(&(id, index)).copied().unwrap_or_default();
                    let offset = d.offset.ok_or_else(|| {
                        format!("struct %{id} `{}`: member {index} has no Offset decoration", self.name(id))
                    })?;
                    let layout = MatrixLayout { stride: d.matrix_stride, row_major: d.row_major };
                    let end = offset.checked_add(self.size_of(member, layout, depth + 1)?).ok_or_else(overflow)?;
                    size = size.max(end);
                }
                Ok(size)
            }
            Type::Pointer { storage: storage::PHYSICAL_STORAGE_BUFFER, .. } => Ok(8),
            t => Err(format!("type %{id} has no size in a block ({t:?})")),
        }
    }

    /// The members of the explicitly laid-out struct `id`, by offset.
    fn members_of(&self, id: u32) -> Result<Vec<PushMember>, String> {
        let Type::Struct { members } = self.ty(id)? else {
            return Err(format!("type %{id} is not a struct"));
        };
        let mut out = Vec::with_capacity(members.len());
        for (index, &member) in members.iter().enumerate() {
            let index = u32::try_from(index).map_err(|_| format!("struct %{id}: too many members"))?;
            let d = self.members.get(&(id, index)).copied().unwrap_or_default();
            let offset = d
                .offset
                .ok_or_else(|| format!("struct %{id} `{}`: member {index} has no Offset decoration", self.name(id)))?;
            let layout = MatrixLayout { stride: d.matrix_stride, row_major: d.row_major };
            let size = self.size_of(member, layout, 1)?;
            let name = self.member_names.get(&(id, index)).cloned().unwrap_or_default();
            out.push(PushMember { name, offset, size });
        }
        out.sort_by_key(|m| m.offset);
        Ok(out)
    }

    /// The workgroup size of entry point `entry`, if it declares one.
    fn local_size(&self, entry: u32) -> Result<Option<[u32; 3]>, String> {
        // A WorkgroupSize built-in constant overrides the execution mode.
        for (id, parts) in &self.composites {
            if self.decorations.get(id).and_then(|d| d.built_in) == Some(BUILT_IN_WORKGROUP_SIZE) {
                return self.size3(parts, true).map(Some).map_err(|e| format!("WorkgroupSize constant %{id}: {e}"));
            }
        }
        for (target, mode, operands, ids) in &self.modes {
            if *target == entry && (*mode == MODE_LOCAL_SIZE || *mode == MODE_LOCAL_SIZE_ID) {
                let ids = *ids || *mode == MODE_LOCAL_SIZE_ID;
                return self.size3(operands, ids).map(Some).map_err(|e| format!("LocalSize of %{entry}: {e}"));
            }
        }
        Ok(None)
    }

    /// Three sizes, given as literals or as ids of constants.
    fn size3(&self, operands: &[u32], ids: bool) -> Result<[u32; 3], String> {
        let mut size = [0u32; 3];
        for (k, s) in size.iter_mut().enumerate() {
            let w = *operands.get(k).ok_or_else(|| format!("{} operands, expected 3", operands.len()))?;
            *s = if ids { self.constant_u32(w)? } else { w };
        }
        Ok(size)
    }
}

/// Reflection of GLSL compiled here: these need the compiler (feature
/// `shader-compiler`; CI runs them).
#[cfg(all(test, feature = "shader-compiler"))]
mod tests {
    use super::*;
    use shaderc::{EnvVersion, OptimizationLevel, ShaderKind, SpirvVersion, TargetEnv};

    /// Compiles GLSL as `shader_compile.rs` does (Vulkan 1.3, SPIR-V 1.6,
    /// optimized for performance, which strips the OpNames).
    fn compile(source: &str, kind: ShaderKind) -> Vec<u32> {
        compile_for(source, kind, EnvVersion::Vulkan1_3, SpirvVersion::V1_6, OptimizationLevel::Performance)
    }

    fn compile_for(
        source: &str,
        kind: ShaderKind,
        env: EnvVersion,
        spirv: SpirvVersion,
        level: OptimizationLevel,
    ) -> Vec<u32> {
        let compiler = shaderc::Compiler::new().expect("shaderc compiler");
        let mut options = shaderc::CompileOptions::new().expect("shaderc options");
        options.set_target_env(TargetEnv::Vulkan, env as u32);
        options.set_target_spirv(spirv);
        options.set_optimization_level(level);
        options.set_warnings_as_errors();
        match compiler.compile_into_spirv(source, kind, "test.glsl", "main", Some(&options)) {
            Ok(a) => a.as_binary().to_vec(),
            Err(e) => panic!("{e}"),
        }
    }

    /// Reflects `source` compiled without optimization (names kept) and as
    /// the project compiles it (names stripped): the two agree but for the
    /// names. Returns the one with names.
    fn reflect_glsl_for(source: &str, kind: ShaderKind, env: EnvVersion, spirv: SpirvVersion) -> Reflection {
        let named = reflect(&compile_for(source, kind, env, spirv, OptimizationLevel::Zero)).expect("reflect");
        let optimized =
            reflect(&compile_for(source, kind, env, spirv, OptimizationLevel::Performance)).expect("reflect");
        let mut stripped = named.clone();
        stripped.bindings.iter_mut().for_each(|b| b.name.clear());
        stripped.push_members.iter_mut().for_each(|m| m.name.clear());
        assert_eq!(optimized, stripped, "optimized vs unoptimized");
        named
    }

    fn reflect_glsl(source: &str, kind: ShaderKind) -> Reflection {
        reflect_glsl_for(source, kind, EnvVersion::Vulkan1_3, SpirvVersion::V1_6)
    }

    fn member(name: &str, offset: u32, size: u32) -> PushMember {
        PushMember { name: name.into(), offset, size }
    }

    fn binding(set: u32, binding: u32, kind: DescriptorKind, name: &str, dim: Option<ImageDim>) -> ReflectedBinding {
        ReflectedBinding { set, binding, kind, name: name.into(), dim, count: 1 }
    }

    const COMPUTE: &str = r#"
        #version 460
        layout(local_size_x = 8, local_size_y = 4) in;
        layout(set = 0, binding = 0) uniform sampler2D color_tex;
        layout(set = 0, binding = 2) uniform sampler3D voxels;
        layout(set = 0, binding = 5, rgba16_snorm) uniform writeonly image2D vis;
        layout(std140, set = 0, binding = 3) uniform Params { vec4 scale; uvec4 counts; } params;
        layout(std430, set = 1, binding = 0) readonly buffer Input { vec4 values[]; } in_buf;
        layout(std430, set = 1, binding = 1) writeonly buffer Output { float results[]; };
        layout(push_constant) uniform Push { mat4 m; vec4 a; uvec4 b; } pc;
        void main() {
            ivec2 p = ivec2(gl_GlobalInvocationID.xy);
            vec4 c = texelFetch(color_tex, p, 0) + textureLod(voxels, vec3(p, 0.0) * params.scale.xyz, 0.0);
            c += pc.m * pc.a + vec4(pc.b) + in_buf.values[p.x] + vec4(params.counts);
            imageStore(vis, p, c);
            results[p.y] = c.x;
        }
    "#;

    #[test]
    fn reflect_compute_shader() {
        let r = reflect_glsl(COMPUTE, ShaderKind::Compute);
        use DescriptorKind::*;
        assert_eq!(
            r.bindings,
            vec![
                binding(0, 0, CombinedImageSampler, "color_tex", Some(ImageDim::D2)),
                binding(0, 2, CombinedImageSampler, "voxels", Some(ImageDim::D3)),
                binding(0, 3, UniformBuffer, "params", None),
                binding(0, 5, StorageImage, "vis", Some(ImageDim::D2)),
                binding(1, 0, StorageBuffer, "in_buf", None),
                // An anonymous block: the block type's name.
                binding(1, 1, StorageBuffer, "Output", None),
            ]
        );
        assert_eq!(r.push_constant_size, Some(96));
        assert_eq!(r.push_members, vec![member("m", 0, 64), member("a", 64, 16), member("b", 80, 16)]);
        assert_eq!(r.local_size, Some([8, 4, 1]));
        assert_eq!(r.execution_model, 5);
    }

    #[test]
    fn arrays_cubes_and_push_layout() {
        // Push constants use the std430 layout: v at 0 (12 bytes), f at 12,
        // arr (stride 8) at 16..40, m3 (3 columns of stride 16) at 48..96, tail at 96.
        let source = r#"
            #version 460
            #extension GL_EXT_nonuniform_qualifier : require
            layout(set = 0, binding = 0) uniform sampler2D maps[4];
            layout(set = 0, binding = 1) uniform samplerCube sky;
            layout(set = 0, binding = 2) uniform sampler1D ramp;
            layout(set = 1, binding = 0) uniform sampler2D any_maps[];
            layout(set = 2, binding = 0) uniform Lights { vec4 color; } lights[3];
            layout(push_constant) uniform Push { vec3 v; float f; vec2 arr[3]; mat3 m3; float tail; } pc;
            layout(location = 0) in vec2 uv;
            layout(location = 1) flat in int which;
            layout(location = 0) out vec4 color;
            void main() {
                color = texture(maps[which & 3], uv) + texture(sky, pc.v) + texture(ramp, uv.x)
                    + texture(any_maps[nonuniformEXT(which)], uv) + lights[which % 3].color
                    + vec4(pc.m3 * pc.v, pc.f + pc.arr[which % 3].x + pc.tail);
            }
        "#;
        let r = reflect_glsl(source, ShaderKind::Fragment);
        use DescriptorKind::*;
        let counted = |mut b: ReflectedBinding, count| {
            b.count = count;
            b
        };
        assert_eq!(
            r.bindings,
            vec![
                counted(binding(0, 0, CombinedImageSampler, "maps", Some(ImageDim::D2)), 4),
                binding(0, 1, CombinedImageSampler, "sky", Some(ImageDim::Cube)),
                binding(0, 2, CombinedImageSampler, "ramp", Some(ImageDim::D1)),
                counted(binding(1, 0, CombinedImageSampler, "any_maps", Some(ImageDim::D2)), 0),
                counted(binding(2, 0, UniformBuffer, "lights", None), 3),
            ]
        );
        assert_eq!(r.push_constant_size, Some(100));
        let members = [("v", 0, 12), ("f", 12, 4), ("arr", 16, 24), ("m3", 48, 48), ("tail", 96, 4)];
        assert_eq!(r.push_members, members.map(|(n, o, s)| member(n, o, s)).to_vec());
        assert_eq!(r.local_size, None);
        assert_eq!(r.execution_model, 4);
    }

    #[test]
    fn no_push_constants() {
        let source = r#"
            #version 460
            layout(set = 0, binding = 0) uniform sampler2D tex;
            layout(location = 0) in vec2 uv;
            layout(location = 0) out vec4 color;
            void main() { color = texture(tex, uv); }
        "#;
        let r = reflect_glsl(source, ShaderKind::Fragment);
        assert_eq!(r.push_constant_size, None);
        assert!(r.push_members.is_empty());
        assert_eq!(r.local_size, None);
        assert_eq!(r.execution_model, 4);
        assert_eq!(r.bindings, vec![binding(0, 0, DescriptorKind::CombinedImageSampler, "tex", Some(ImageDim::D2))]);
    }

    #[test]
    fn buffer_block_of_spirv_1_0() {
        // Before SPIR-V 1.3, std430 buffers are Uniform variables of BufferBlock structs.
        let source = r#"
            #version 450
            layout(local_size_x = 64) in;
            layout(std430, set = 0, binding = 0) buffer Data { uint values[]; } data;
            layout(std140, set = 0, binding = 1) uniform Params { uint n; } params;
            void main() { data.values[gl_GlobalInvocationID.x] *= params.n; }
        "#;
        let r = reflect_glsl_for(source, ShaderKind::Compute, EnvVersion::Vulkan1_0, SpirvVersion::V1_0);
        assert_eq!(
            r.bindings,
            vec![
                binding(0, 0, DescriptorKind::StorageBuffer, "data", None),
                binding(0, 1, DescriptorKind::UniformBuffer, "params", None),
            ]
        );
        assert_eq!(r.local_size, Some([64, 1, 1]));
    }

    #[test]
    fn workgroup_size_from_specialization_constant() {
        // local_size_x_id: SPIR-V 1.6 has LocalSizeId with a spec constant
        // (its default: local_size_x); SPIR-V 1.0 has LocalSize literals of
        // 1 and the true size in a WorkgroupSize built-in composite.
        let source = r#"
            #version 460
            layout(local_size_x = 16, local_size_x_id = 0, local_size_y = 2) in;
            layout(std430, set = 0, binding = 0) buffer Data { uint values[]; };
            void main() { values[gl_GlobalInvocationID.x] = gl_WorkGroupSize.x; }
        "#;
        let r = reflect_glsl(source, ShaderKind::Compute);
        assert_eq!(r.local_size, Some([16, 2, 1]));
        let r = reflect_glsl_for(source, ShaderKind::Compute, EnvVersion::Vulkan1_0, SpirvVersion::V1_0);
        assert_eq!(r.local_size, Some([16, 2, 1]));
        // The built-in wins over LocalSize (hand-assembled: the two differ).
        let mut w = header();
        w.extend(inst(op::ENTRY_POINT, &[5, 1, 0x6e69_616d, 0]));
        w.extend(inst(op::EXECUTION_MODE, &[1, MODE_LOCAL_SIZE, 1, 1, 1]));
        w.extend(inst(op::DECORATE, &[9, decoration::BUILT_IN, BUILT_IN_WORKGROUP_SIZE]));
        w.extend(inst(op::TYPE_INT, &[2, 32, 0]));
        w.extend(inst(op::TYPE_VECTOR, &[3, 2, 3]));
        w.extend(inst(op::SPEC_CONSTANT, &[2, 4, 32]));
        w.extend(inst(op::CONSTANT, &[2, 5, 1]));
        w.extend(inst(op::SPEC_CONSTANT_COMPOSITE, &[3, 9, 4, 5, 5]));
        assert_eq!(reflect(&w).expect("reflect").local_size, Some([32, 1, 1]));
    }

    const VERTEX: &str = r#"
        #version 460
        layout(set = 0, binding = 0) uniform Frame { mat4 view_proj; vec4 eye; } frame;
        layout(push_constant) uniform Push { mat4 model; } pc;
        layout(location = 0) in vec3 position;
        void main() { gl_Position = frame.view_proj * pc.model * vec4(position, 1.0); }
    "#;

    #[test]
    fn merge_vertex_and_fragment() {
        let fragment = r#"
            #version 460
            layout(set = 0, binding = 0) uniform Frame { mat4 view_proj; vec4 eye; } frame;
            layout(set = 0, binding = 1) uniform sampler2D albedo;
            layout(push_constant) uniform Push { layout(offset = 64) vec4 tint; } pc;
            layout(location = 0) out vec4 color;
            void main() { color = texture(albedo, frame.eye.xy) * pc.tint; }
        "#;
        let vs = reflect_glsl(VERTEX, ShaderKind::Vertex);
        let fs = reflect_glsl(fragment, ShaderKind::Fragment);
        assert_eq!(vs.execution_model, 0);
        assert_eq!(vs.push_constant_size, Some(64));
        assert_eq!(fs.push_constant_size, Some(80));
        let merged = merge(&[vs, fs]).expect("merge");
        assert_eq!(
            merged,
            Reflection {
                bindings: vec![
                    binding(0, 0, DescriptorKind::UniformBuffer, "frame", None),
                    binding(0, 1, DescriptorKind::CombinedImageSampler, "albedo", Some(ImageDim::D2)),
                ],
                push_constant_size: Some(80),
                push_members: vec![member("model", 0, 64), member("tint", 64, 16)],
                local_size: None,
                workgroup_bytes: 0,
                execution_model: 0,
            }
        );
    }

    #[test]
    fn merge_conflict_names_both() {
        let fragment = r#"
            #version 460
            layout(set = 0, binding = 0) uniform sampler2D albedo;
            layout(location = 0) out vec4 color;
            void main() { color = texture(albedo, vec2(0.5)); }
        "#;
        let vs = reflect_glsl(VERTEX, ShaderKind::Vertex);
        let fs = reflect_glsl(fragment, ShaderKind::Fragment);
        let e = merge(&[vs, fs]).expect_err("conflicting kinds");
        for part in
            ["set 0 binding 0", "`frame`", "uniform buffer", "vertex", "`albedo`", "combined image sampler", "fragment"]
        {
            assert!(e.contains(part), "{e:?} lacks {part:?}");
        }
        // Stripped names (the project's optimized SPIR-V): the kinds and stages alone.
        let vs = reflect(&compile(VERTEX, ShaderKind::Vertex)).expect("reflect vertex");
        let fs = reflect(&compile(fragment, ShaderKind::Fragment)).expect("reflect fragment");
        assert_eq!(
            merge(&[vs, fs]).expect_err("conflicting kinds"),
            "set 0 binding 0: a uniform buffer in the vertex stage but a combined image sampler (D2) in the fragment stage"
        );
        assert!(merge(&[]).is_err());
    }

    /// Instruction words: (word count << 16) | opcode, then the operands.
    fn inst(opcode: u32, operands: &[u32]) -> Vec<u32> {
        let mut w = vec![((operands.len() as u32 + 1) << 16) | opcode];
        w.extend_from_slice(operands);
        w
    }

    fn header() -> Vec<u32> {
        vec![MAGIC, 0x0001_0600, 0, 100, 0]
    }

    /// Word offsets where instructions start, and the module's length.
    fn instruction_starts(words: &[u32]) -> Vec<usize> {
        let mut starts = vec![];
        let mut at = HEADER_WORDS;
        while at < words.len() {
            starts.push(at);
            at += (words[at] >> 16) as usize;
        }
        starts.push(words.len());
        starts
    }

    #[test]
    fn malformed_input_is_an_error() {
        let words = compile(COMPUTE, ShaderKind::Compute);
        assert!(reflect(&[]).is_err());
        assert!(reflect(&words[..3]).is_err());
        let mut bad_magic = words.clone();
        bad_magic[0] = 0xdead_beef;
        assert!(reflect(&bad_magic).unwrap_err().contains("magic"));
        let swapped: Vec<u32> = words.iter().map(|w| w.swap_bytes()).collect();
        assert!(reflect(&swapped).unwrap_err().contains("byte-swapped"));
        // Cut inside an instruction: truncated. Cut at every length: no panic.
        let starts = instruction_starts(&words);
        for len in 0..words.len() {
            let r = reflect(&words[..len]);
            if len < HEADER_WORDS || !starts.contains(&len) {
                assert!(r.is_err(), "truncated at {len} of {} words: {r:?}", words.len());
            }
        }
        let mut zero = header();
        zero.extend(inst(op::TYPE_VOID, &[1]));
        zero.push(0);
        assert!(reflect(&zero).unwrap_err().contains("word count 0"));
        // No entry point.
        assert!(reflect(&header()).is_err());
    }

    #[test]
    fn unknown_variable_type_is_an_error() {
        let mut w = header();
        w.extend(inst(op::ENTRY_POINT, &[5, 1, 0x6e69_616d, 0]));
        w.extend(inst(op::DECORATE, &[2, decoration::DESCRIPTOR_SET, 0]));
        w.extend(inst(op::DECORATE, &[2, decoration::BINDING, 0]));
        w.extend(inst(op::VARIABLE, &[42, 2, storage::UNIFORM_CONSTANT]));
        let e = reflect(&w).unwrap_err();
        assert!(e.contains("%42"), "{e}");
        // A pointer to an unknown type, and a push block with an unknown member type.
        let mut w = header();
        w.extend(inst(op::ENTRY_POINT, &[5, 1, 0x6e69_616d, 0]));
        w.extend(inst(op::TYPE_POINTER, &[3, storage::STORAGE_BUFFER, 43]));
        w.extend(inst(op::VARIABLE, &[3, 2, storage::STORAGE_BUFFER]));
        assert!(reflect(&w).unwrap_err().contains("%43"));
        let mut w = header();
        w.extend(inst(op::ENTRY_POINT, &[5, 1, 0x6e69_616d, 0]));
        w.extend(inst(op::TYPE_STRUCT, &[4, 44]));
        w.extend(inst(op::MEMBER_DECORATE, &[4, 0, decoration::OFFSET, 0]));
        w.extend(inst(op::TYPE_POINTER, &[3, storage::PUSH_CONSTANT, 4]));
        w.extend(inst(op::VARIABLE, &[3, 2, storage::PUSH_CONSTANT]));
        assert!(reflect(&w).unwrap_err().contains("%44"));
        // A struct that contains itself: an error, not a stack overflow.
        let mut w = header();
        w.extend(inst(op::ENTRY_POINT, &[5, 1, 0x6e69_616d, 0]));
        w.extend(inst(op::TYPE_STRUCT, &[4, 4]));
        w.extend(inst(op::MEMBER_DECORATE, &[4, 0, decoration::OFFSET, 0]));
        w.extend(inst(op::TYPE_POINTER, &[3, storage::PUSH_CONSTANT, 4]));
        w.extend(inst(op::VARIABLE, &[3, 2, storage::PUSH_CONSTANT]));
        assert!(reflect(&w).is_err());
    }

    #[test]
    fn corrupted_words_do_not_panic() {
        let words = compile(COMPUTE, ShaderKind::Compute);
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..2000 {
            let mut w = words.clone();
            for _ in 0..1 + next() % 4 {
                let at = HEADER_WORDS + (next() as usize) % (w.len() - HEADER_WORDS);
                w[at] = match next() % 3 {
                    0 => next() as u32,
                    1 => w[at] ^ (1 << (next() % 32)),
                    _ => (next() % 64) as u32,
                };
            }
            let _ = reflect(&w);
        }
    }

    #[test]
    fn shared_variables_are_sized_packed() {
        let r = reflect_glsl(
            "#version 450\nlayout(local_size_x = 64) in;\n\
             struct Pair { vec3 a; uint b; };\n\
             shared float f[100];\nshared vec4 v[10];\nshared Pair p[3];\nshared bool flag;\n\
             layout(set = 0, binding = 0) buffer B { float o[]; };\n\
             void main() { f[gl_LocalInvocationIndex] = 1.0; v[0] = vec4(f[1]); p[0].b = 1u; flag = true;\n\
             barrier(); o[0] = f[2] + v[1].x + float(p[1].b) + float(flag); }",
            ShaderKind::Compute,
        );
        // 400 + 160 + 3 × 16 + 4.
        assert_eq!(r.workgroup_bytes, 612);
        let none = reflect_glsl("#version 450\nlayout(local_size_x = 1) in;\nvoid main() {}", ShaderKind::Compute);
        assert_eq!(none.workgroup_bytes, 0);
    }
}
