//! Arrays larger than one storage binding. One storage binding holds at most the adapter's
//! `max_storage_buffer_binding_size` (128 MiB on lavapipe, and wgpu's default on many GPUs:
//! 4M records of 32 bytes), while one buffer may be far larger (`max_buffer_size`, 2 GiB on
//! lavapipe). So a large array lives in one buffer bound as up to [`MAX_PAGES`] *pages*, each a
//! binding of a power-of-two number of elements, and the kernels reach element `e` through an
//! accessor that picks page `e >> shift`.
//!
//! In the WGSL sources a paged array is an ordinary declaration marked `// paged:` and what it
//! is indexed by (its [`Role`], which sets how many pages it may need):
//!
//! ```text
//! @group(0) @binding(4) var<storage, read> prims: array<PrimAabb>; // paged: records
//! ```
//!
//! which [`expand`] turns into one binding per page (page `p` at binding `4 + PAGE_STRIDE·p`)
//! and the functions `prims_ld(e)` and, for `read_write`, `prims_st(e, v)`. With one page the
//! accessor is the plain index, so a scene that fits one binding runs the code it always did;
//! only a scene that needs more compiles kernels with more pages. `Kernel` binds the pages of a
//! marked binding on its own (`gpu::harness`), from the buffer the caller gives for it.

use super::{GpuContext, GpuError};

/// The most pages one array may have.
pub const MAX_PAGES: u32 = 8;
/// Page `p` of an array whose page 0 is binding `b` is binding `b + PAGE_STRIDE · p`.
pub const PAGE_STRIDE: u32 = 32;
/// The smallest page `HART_MAX_BINDING_BYTES` may ask for (keeps pages aligned to any
/// adapter's `min_storage_buffer_offset_alignment`).
pub const MIN_BINDING_BYTES: u64 = 4096;

/// What an array is indexed by, which decides how many pages it may need: the marker after
/// `// paged:` in a declaration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Role {
    /// Per vertex: positions, key frames, normals (3 words), skin joints and weights (16 bytes).
    Vertices,
    /// Per triangle: indices (3 words), leaf order, moved flags, materials (a word).
    Triangles,
    /// primAABBs and triAccels: 32 bytes per triangle.
    Records,
    /// The watertight IST's triVerts: 48 bytes per triangle (which the watertight IST reads
    /// where Wald's reads the triAccels).
    Verts,
    /// Tree nodes (32 bytes) and the refit's node lists.
    Nodes,
    /// What shading reads of a triangle (`TriShade`): 64 bytes per triangle.
    Shading,
}

impl Role {
    const ALL: [Role; 6] = [Role::Vertices, Role::Triangles, Role::Records, Role::Verts, Role::Nodes, Role::Shading];

    fn parse(s: &str) -> Option<Role> {
        Role::ALL.into_iter().find(|r| r.name() == s)
    }

    pub fn name(self) -> &'static str {
        match self {
            Role::Vertices => "vertices",
            Role::Triangles => "triangles",
            Role::Records => "records",
            Role::Verts => "verts",
            Role::Nodes => "nodes",
            Role::Shading => "shading",
        }
    }
}

/// How a kernel's paged arrays are split: the bytes a page may hold, and the pages of each
/// [`Role`] (in `Role::ALL` order).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Paging {
    pub binding_bytes: u64,
    pub pages: [u32; 6],
}

impl Paging {
    /// One page per array: what every scene that fits one binding uses.
    pub const ONE: Paging = Paging { binding_bytes: u64::MAX, pages: [1; 6] };

    /// The pages of arrays of `role`.
    pub fn of(&self, role: Role) -> u32 {
        self.pages[role as usize]
    }

    /// The most pages any role has.
    pub fn most(&self) -> u32 {
        self.pages.into_iter().max().unwrap_or(1)
    }

    /// Enough pages of `ctx.page_bytes` for every array of `arrays` (its role, a name for the
    /// message, its size in bytes), or an error that names the first array this adapter cannot
    /// hold at all: more than [`MAX_PAGES`] pages, or more than one buffer may hold.
    pub fn for_arrays(ctx: &GpuContext, arrays: &[(Role, &str, u64)]) -> Result<Paging, GpuError> {
        let binding_bytes = ctx.page_bytes;
        let max_buffer = ctx.device.limits().max_buffer_size;
        let mut pages = [1u32; 6];
        for &(role, what, bytes) in arrays {
            // Pages hold a power of two of 16-byte words (of 4-byte words where a page is
            // smaller): every element size here divides it.
            let per_page = page_elems(binding_bytes, 16) * 16;
            let need = bytes.div_ceil(per_page).max(1);
            if bytes > max_buffer || need > MAX_PAGES as u64 {
                return Err(GpuError::Validation {
                    what: "paging".into(),
                    message: format!(
                        "{what}: {} do not fit this adapter: at most {MAX_PAGES} bindings of {} in one buffer of at \
                         most {}",
                        size_text(bytes),
                        size_text(per_page),
                        size_text(max_buffer)
                    ),
                });
            }
            let p = &mut pages[role as usize];
            *p = (*p).max(need as u32);
        }
        Ok(if pages == [1; 6] { Paging::ONE } else { Paging { binding_bytes, pages } })
    }

    /// log2 of the elements of `elem_bytes` bytes one page holds.
    pub fn shift(&self, elem_bytes: u64) -> u32 {
        page_elems(self.binding_bytes, elem_bytes).trailing_zeros()
    }
}

/// Bytes for a message: GiB from 1 GiB up, MiB from 1 MiB up, else KiB.
pub fn size_text(bytes: u64) -> String {
    if bytes >= 1 << 30 {
        format!("{:.2} GiB", bytes as f64 / (1u64 << 30) as f64)
    } else if bytes >= 1 << 20 {
        format!("{:.1} MiB", bytes as f64 / (1u64 << 20) as f64)
    } else {
        format!("{:.1} KiB", bytes as f64 / 1024.0)
    }
}

/// The largest power of two of `elem_bytes`-byte elements within `binding_bytes`, at most 2^31.
fn page_elems(binding_bytes: u64, elem_bytes: u64) -> u64 {
    let n = (binding_bytes / elem_bytes).clamp(1, 1 << 31);
    1 << (63 - n.leading_zeros())
}

/// The page size of an adapter whose binding limit is `adapter`: that limit, or `asked` when
/// it is smaller (rounded down to a power of two, at least [`MIN_BINDING_BYTES`]).
pub fn page_bytes_for(adapter: u64, asked: Option<u64>) -> u64 {
    match asked {
        Some(b) => {
            let b = b.max(MIN_BINDING_BYTES);
            (1u64 << (63 - b.leading_zeros())).min(adapter)
        }
        None => adapter,
    }
}

/// The size in bytes of one element of a paged array's WGSL type.
pub fn elem_bytes(ty: &str) -> u64 {
    match ty {
        "u32" | "f32" => 4,
        "vec4<f32>" | "vec4<u32>" => 16,
        "PrimAabb" | "TriAccel" | "Node" => 32,
        "TriShade" => 64,
        other => panic!("a paged array of {other}: add its size to gpu::pages::elem_bytes"),
    }
}

/// A binding marked `// paged: ROLE` in a kernel's source: its page-0 binding, element size
/// and role.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PagedBinding {
    pub binding: u32,
    pub elem_bytes: u64,
    pub role: Role,
}

/// The source with every `// paged` declaration expanded for `paging`, and those bindings.
pub fn expand(src: &str, paging: &Paging) -> (String, Vec<PagedBinding>) {
    let mut out = String::with_capacity(src.len() + 1024);
    let mut paged = Vec::new();
    for line in src.lines() {
        match parse(line) {
            Some(d) => {
                let eb = elem_bytes(d.ty);
                paged.push(PagedBinding { binding: d.binding, elem_bytes: eb, role: d.role });
                out.push_str(&declare(&d, paging.of(d.role), paging.shift(eb)));
            }
            None => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    (out, paged)
}

struct Decl<'a> {
    role: Role,
    group: &'a str,
    binding: u32,
    access: &'a str,
    name: &'a str,
    ty: &'a str,
}

/// `@group(G) @binding(B) var<storage, ACCESS> NAME: array<TYPE>; // paged: ROLE`
fn parse(line: &str) -> Option<Decl<'_>> {
    let (decl, role) = line.split_once("// paged:")?;
    let role = Role::parse(role.trim()).unwrap_or_else(|| panic!("unknown paged role in {line:?}"));
    let decl = decl.trim();
    let (group, rest) = decl.strip_prefix("@group(")?.split_once(')')?;
    let (binding, rest) = rest.trim().strip_prefix("@binding(")?.split_once(')')?;
    let (access, rest) = rest.trim().strip_prefix("var<storage,")?.split_once('>')?;
    let (name, rest) = rest.split_once(':')?;
    let ty = rest.trim().strip_prefix("array<")?.strip_suffix(">;")?;
    Some(Decl { role, group, binding: binding.parse().ok()?, access: access.trim(), name: name.trim(), ty })
}

fn declare(d: &Decl, pages: u32, shift: u32) -> String {
    let Decl { group, binding, access, name, ty, .. } = d;
    let mut s = String::new();
    for p in 0..pages {
        s.push_str(&format!(
            "@group({group}) @binding({}) var<storage, {access}> {name}_p{p}: array<{ty}>;\n",
            binding + PAGE_STRIDE * p
        ));
    }
    // Page p of element e: e >> shift; the last page takes any e beyond (the host never asks).
    let pick = |body: &dyn Fn(u32) -> String| -> String {
        if pages == 1 {
            return format!("    {}\n", body(0));
        }
        let mut s = format!("    let p = e >> {shift}u;\n    let j = e & {}u;\n", (1u64 << shift) - 1);
        for p in 0..pages - 1 {
            s.push_str(&format!("    if (p == {p}u) {{ {} }}\n", body(p)));
        }
        s.push_str(&format!("    {}\n", body(pages - 1)));
        s
    };
    let index = if pages == 1 { "e" } else { "j" };
    s.push_str(&format!("fn {name}_ld(e: u32) -> {ty} {{\n"));
    s.push_str(&pick(&|p| format!("return {name}_p{p}[{index}];")));
    s.push_str("}\n");
    if *access == "read_write" {
        s.push_str(&format!("fn {name}_st(e: u32, v: {ty}) {{\n"));
        s.push_str(&pick(&|p| format!("{name}_p{p}[{index}] = v; return;")));
        s.push_str("}\n");
    }
    s
}

/// The bind group entries of a paged binding: page `p` is the range of `buffer` from
/// `p · page bytes`; a page past the buffer's end (never read) repeats page 0, since another
/// buffer in both a read and a read-write binding of one dispatch would conflict.
pub fn entries<'a>(b: &PagedBinding, paging: &Paging, buffer: &'a wgpu::Buffer) -> Vec<wgpu::BindGroupEntry<'a>> {
    let page_bytes = (1u64 << paging.shift(b.elem_bytes)) * b.elem_bytes;
    let pages = paging.of(b.role);
    (0..pages)
        .map(|p| {
            let binding = b.binding + PAGE_STRIDE * p;
            let offset = p as u64 * page_bytes;
            let resource = if pages == 1 {
                buffer.as_entire_binding()
            } else {
                let offset = if offset < buffer.size() { offset } else { 0 };
                let size = (buffer.size() - offset).min(page_bytes);
                wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer,
                    offset,
                    size: std::num::NonZeroU64::new(size),
                })
            };
            wgpu::BindGroupEntry { binding, resource }
        })
        .collect()
}
