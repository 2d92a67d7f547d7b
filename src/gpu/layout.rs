//! Every struct and constant block that the host and a kernel share is defined once, in Rust,
//! and the kernels' WGSL declarations are generated from it. A struct is declared through
//! [`wgsl_struct!`](crate::wgsl_struct), which records its field names, types, offsets and sizes
//! as the compiler laid them out and writes the WGSL `struct` ([`StructLayout::declaration`]);
//! a constant block through [`wgsl_consts!`](crate::wgsl_consts), which writes WGSL `const`s.
//! `gpu::shaders` puts the declarations before the sources that use them, and
//! `tests/layout_contract.rs` checks the generator: naga lays out every generated struct as
//! Rust did, and no WGSL file declares a generated name again.

/// One field of a Rust mirror.
#[derive(Clone, Copy, Debug)]
pub struct Field {
    pub name: &'static str,
    pub offset: usize,
    pub size: usize,
    /// The WGSL members it spans, when they are not one member of the same name: a `[f32; 3]`
    /// is three scalar members in WGSL (a `vec3` would be 16-byte aligned), and some names are
    /// reserved there (`meta`).
    pub wgsl: &'static [&'static str],
    /// The field's WGSL type, and the type of each of its members when it spans several.
    pub ty: fn() -> String,
    pub elem: fn() -> String,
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

impl StructLayout {
    /// The WGSL declaration of the struct: one member per field, or per part of a field that
    /// spans several members.
    pub fn declaration(&self) -> String {
        let mut s = format!("struct {} {{\n", self.wgsl);
        for f in self.fields {
            if f.wgsl.is_empty() {
                s.push_str(&format!("    {}: {},\n", f.name, (f.ty)()));
            } else {
                let elem = (f.elem)();
                for m in f.wgsl {
                    s.push_str(&format!("    {m}: {elem},\n"));
                }
            }
        }
        s.push_str("}\n");
        s
    }
}

/// A `#[repr(C)]` type whose WGSL struct is generated from it.
pub trait WgslStruct {
    const LAYOUT: StructLayout;
}

/// A Rust type's WGSL type: scalars as themselves, `[T; 2..=4]` as vectors (a `[f32; 3]` then
/// starts 16-byte aligned in WGSL, which the layout test catches where Rust packs it tighter:
/// split such a field into scalar members with `@wgsl [x, y, z]`), longer arrays as arrays, and
/// a [`WgslStruct`] as its struct.
pub trait WgslType {
    fn wgsl_type() -> String;
    /// The type of each member a field of this type spans when it is split.
    fn wgsl_elem() -> String {
        Self::wgsl_type()
    }
}

macro_rules! scalar {
    ($($t:ty => $w:literal),*) => {
        $(impl WgslType for $t {
            fn wgsl_type() -> String {
                $w.into()
            }
        })*
    };
}
scalar!(u32 => "u32", i32 => "i32", f32 => "f32");

impl<T: WgslType, const N: usize> WgslType for [T; N] {
    fn wgsl_type() -> String {
        match N {
            2..=4 => format!("vec{N}<{}>", T::wgsl_type()),
            _ => format!("array<{}, {N}>", T::wgsl_type()),
        }
    }
    fn wgsl_elem() -> String {
        T::wgsl_type()
    }
}

/// The WGSL declarations of `layouts`, in order (WGSL lets a struct name a later one).
pub fn declarations(layouts: &[StructLayout]) -> String {
    layouts.iter().map(StructLayout::declaration).collect::<Vec<_>>().join("\n")
}

/// Declares a `#[repr(C)]` struct shared with the kernels and implements
/// [`WgslStruct`](crate::gpu::layout::WgslStruct) and
/// [`WgslType`](crate::gpu::layout::WgslType) for it. `@wgsl Name;` first names the WGSL
/// struct when it differs from the Rust one; `@wgsl [a, b, c]` before a field names the WGSL
/// members it spans (equal parts of it, each of the array's element type) when they differ
/// from the field.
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
                    ty: <$ty as $crate::gpu::layout::WgslType>::wgsl_type,
                    elem: <$ty as $crate::gpu::layout::WgslType>::wgsl_elem,
                }),*],
            };
        }

        impl $crate::gpu::layout::WgslType for $name {
            fn wgsl_type() -> String {
                <$name as $crate::gpu::layout::WgslStruct>::LAYOUT.wgsl.into()
            }
        }
    };
    (@name $name:ident) => { stringify!($name) };
    (@name $name:ident, $wgsl:ident) => { stringify!($wgsl) };
}

/// Declares `pub const`s shared with the kernels and a function `wgsl()` that writes them as
/// WGSL `const NAME: u32` declarations, each name after `$prefix`.
#[macro_export]
macro_rules! wgsl_consts {
    ($prefix:literal; $($(#[$meta:meta])* pub const $name:ident : $ty:ty = $value:expr;)*) => {
        $($(#[$meta])* pub const $name: $ty = $value;)*

        /// These constants as WGSL declarations.
        pub fn wgsl() -> String {
            let mut s = String::new();
            $(s.push_str(&format!("const {}{}: u32 = {}u;\n", $prefix, stringify!($name), $name));)*
            s
        }
    };
}
