//! The layout contract between WGSL structs and their Rust mirrors. A mirror is declared through
//! [`wgsl_struct!`](crate::wgsl_struct), which records its field names, offsets and sizes as the
//! compiler laid them out; [`mirrors`] lists every mirror with the WGSL module that declares its
//! struct, and `tests/layout_contract.rs` reflects those modules with naga and compares member
//! names, offsets, sizes and the struct's size.

/// One field of a Rust mirror.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Field {
    pub name: &'static str,
    pub offset: usize,
    pub size: usize,
    /// The WGSL members it spans, when they are not one member of the same name: a `[f32; 3]`
    /// is three scalar members in WGSL (a `vec3` would be 16-byte aligned), and some names are
    /// reserved there (`meta`).
    pub wgsl: &'static [&'static str],
}

impl Field {
    /// The WGSL members this field is laid out as: (name, offset, size).
    pub fn members(&self) -> Vec<(String, usize, usize)> {
        if self.wgsl.is_empty() {
            return vec![(self.name.to_string(), self.offset, self.size)];
        }
        let part = self.size / self.wgsl.len();
        self.wgsl.iter().enumerate().map(|(i, n)| (n.to_string(), self.offset + i * part, part)).collect()
    }
}

/// A Rust mirror's layout, and the WGSL struct it mirrors.
#[derive(Clone, Copy, Debug)]
pub struct StructLayout {
    /// The WGSL struct's name.
    pub wgsl: &'static str,
    /// The Rust type's name.
    pub rust: &'static str,
    pub size: usize,
    pub fields: &'static [Field],
}

/// A `#[repr(C)]` type that mirrors a WGSL struct.
pub trait WgslStruct {
    const LAYOUT: StructLayout;
}

/// Declares a `#[repr(C)]` struct that mirrors a WGSL struct and implements
/// [`WgslStruct`](crate::gpu::layout::WgslStruct) for it. `@wgsl Name;` first names the WGSL
/// struct when it differs from the Rust one; `@wgsl [a, b, c]` before a field names the WGSL
/// members it spans (equal parts of it) when they differ from the field.
#[macro_export]
macro_rules! wgsl_struct {
    (
        $(@wgsl $wgsl:ident;)?
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $($(#[$fmeta:meta])* $(@wgsl [$($member:ident),+])? $fvis:vis $field:ident : $ty:ty),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[repr(C)]
        $vis struct $name {
            $($(#[$fmeta])* $fvis $field: $ty),*
        }

        impl $crate::gpu::layout::WgslStruct for $name {
            const LAYOUT: $crate::gpu::layout::StructLayout = $crate::gpu::layout::StructLayout {
                wgsl: $crate::wgsl_struct!(@name $name $(, $wgsl)?),
                rust: stringify!($name),
                size: std::mem::size_of::<$name>(),
                fields: &[$($crate::gpu::layout::Field {
                    name: stringify!($field),
                    offset: std::mem::offset_of!($name, $field),
                    size: std::mem::size_of::<$ty>(),
                    wgsl: &[$($(stringify!($member)),+)?],
                }),*],
            };
        }
    };
    (@name $name:ident) => { stringify!($name) };
    (@name $name:ident, $wgsl:ident) => { stringify!($wgsl) };
}

/// Every Rust mirror of a WGSL struct, with the name and the source of a kernel that declares
/// it (its shared parts included).
pub fn mirrors() -> Vec<(&'static str, String, StructLayout)> {
    use super::shaders;
    use crate::golden::{ray::Ray, shade};
    use crate::records::{PrimAabb, TriAccel};
    fn of<T: WgslStruct>() -> StructLayout {
        T::LAYOUT
    }
    vec![
        ("tni", shaders::one_page(&shaders::tni()), of::<Ray>()),
        ("tni", shaders::one_page(&shaders::tni()), of::<crate::bvh::Node>()),
        ("tni", shaders::one_page(&shaders::tni()), of::<PrimAabb>()),
        ("tni", shaders::one_page(&shaders::tni()), of::<TriAccel>()),
        ("tni", shaders::one_page(&shaders::tni()), of::<super::tni::HitRecord>()),
        ("tni", shaders::one_page(&shaders::tni()), of::<super::tni::Params>()),
        ("tni_caches", shaders::one_page(&shaders::tni_caches()), of::<super::tni::CacheParams>()),
        ("plain", shaders::one_page(&shaders::plain()), of::<super::plain::PlainParams>()),
        ("shade", shaders::one_page(&shaders::shade()), of::<shade::Path>()),
        ("shade", shaders::one_page(&shaders::shade()), of::<shade::Emit>()),
        ("shade", shaders::one_page(&shaders::shade()), of::<shade::TriShade>()),
        ("shade", shaders::one_page(&shaders::shade()), of::<super::wavefront::ShadeParams>()),
        ("raygen", shaders::one_page(&shaders::raygen()), of::<super::raygen::CameraParams>()),
        ("gtu_geometry", shaders::one_page(&shaders::gtu_geometry()), of::<super::gtu::GtuParams>()),
    ]
}
