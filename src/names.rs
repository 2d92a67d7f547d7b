//! Names for the library's setting enums, as the command line and the JSON outputs spell them:
//! [`Named`] and `FromStr`/`Display` through [`named_enum!`](crate::named_enum). The host's
//! command-line parser is built on these; the library does not depend on it.

/// An enum whose values have names.
pub trait Named: Sized + Copy + 'static {
    /// Every value's name, in declaration order.
    const NAMES: &'static [&'static str];
    fn name(self) -> &'static str;
}

/// Implements [`Named`], `FromStr` (an unknown name is an error that lists the names) and
/// `Display` for an enum, from its variants' names.
#[macro_export]
macro_rules! named_enum {
    ($t:ident { $($v:ident => $n:literal),+ $(,)? }) => {
        impl $t {
            /// The value's name, as the command line and the JSON outputs spell it.
            pub fn name(self) -> &'static str {
                match self {
                    $($t::$v => $n),+
                }
            }
        }

        impl $crate::names::Named for $t {
            const NAMES: &'static [&'static str] = &[$($n),+];
            fn name(self) -> &'static str {
                $t::name(self)
            }
        }

        impl std::str::FromStr for $t {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                match s {
                    $($n => Ok($t::$v),)+
                    _ => Err(format!(
                        "{s:?} is not one of {}",
                        <$t as $crate::names::Named>::NAMES.join(", ")
                    )),
                }
            }
        }

        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}
