//! The shared numeric vocabulary: geometry in f64 (`DVec3`), imported everywhere; the
//! axis-aligned box and the seeded generator that tests, benches and query sets share;
//! the one way an enum of named choices is declared ([`id_enum!`](crate::id_enum), [`IdEnum`]).

pub use glam::{DMat3, DMat4, DQuat, DVec3};

/// Axis-aligned bounding box in f64 (`min ≤ max` per axis once any point was added).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Smallest corner.
    pub min: DVec3,
    /// Largest corner.
    pub max: DVec3,
}

impl Aabb {
    /// The empty box: adding any point makes it that point.
    pub const EMPTY: Self = Self {
        min: DVec3::splat(f64::INFINITY),
        max: DVec3::splat(f64::NEG_INFINITY),
    };

    /// The smallest box holding every point (the empty box for no points).
    pub fn from_points<'a>(points: impl IntoIterator<Item = &'a DVec3>) -> Self {
        points.into_iter().fold(Self::EMPTY, |b, p| b.including(*p))
    }

    /// This box grown to hold `p`.
    #[must_use]
    pub fn including(self, p: DVec3) -> Self {
        Self {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// Whether no point was added.
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x
    }

    /// Length of the diagonal ‖max − min‖ (0 for the empty box).
    pub fn diagonal(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            (self.max - self.min).length()
        }
    }

    /// Centre of the box.
    pub fn center(&self) -> DVec3 {
        (self.min + self.max) * 0.5
    }

    /// The eight corners (corner k takes max along x, y, z where bit 0, 1, 2 of k is set).
    pub fn corners(&self) -> [DVec3; 8] {
        std::array::from_fn(|k| {
            DVec3::new(
                if k & 1 == 0 { self.min.x } else { self.max.x },
                if k & 2 == 0 { self.min.y } else { self.max.y },
                if k & 4 == 0 { self.min.z } else { self.max.z },
            )
        })
    }
}

/// Deterministic uniform numbers in [0, 1) from a 64-bit linear congruential generator
/// (Knuth's MMIX constants): reproducible query sets for benches and tests without a
/// random-number crate.
#[derive(Debug, Clone)]
pub struct UnitRandom(u64);

impl UnitRandom {
    /// A generator starting from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next number in [0, 1) (53 random bits).
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// An enum whose variants have stable names (`id`s): parameter choices, CLI flags,
/// scenario keys. Implemented only by [`id_enum!`](crate::id_enum), so that every list of choices the
/// lessons, the CLI and the files offer is the enum's own, in its order.
pub trait IdEnum: Copy + Sized + 'static {
    /// The enum's name, for messages (`ProxyKind`).
    const NAME: &'static str;
    /// Every variant, in declaration order.
    const VARIANTS: &'static [Self];
    /// The names of [`IdEnum::VARIANTS`], in that order.
    const NAMES: &'static [&'static str];
    /// This variant's name.
    fn name(self) -> &'static str;
    /// The variant named `id`, if any.
    fn parse_id(id: &str) -> Option<Self> {
        Self::NAMES
            .iter()
            .position(|n| *n == id)
            .map(|k| Self::VARIANTS[k])
    }
}

/// Declares an enum whose variants are named by string ids, with `ALL` (every
/// variant, in order), `IDS` (their ids), `id()`, `from_id()` and [`IdEnum`]:
///
/// ```
/// geolab::id_enum! {
///     /// How a thing is coloured.
///     #[derive(Debug, Clone, Copy, PartialEq, Eq)]
///     pub enum Colouring {
///         /// By value.
///         Value = "value",
///         /// Plain.
///         Plain = "plain",
///     }
/// }
/// assert_eq!(Colouring::IDS, ["value", "plain"]);
/// assert_eq!(Colouring::from_id("plain"), Some(Colouring::Plain));
/// assert_eq!(Colouring::Value.id(), "value");
/// ```
#[macro_export]
macro_rules! id_enum {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident {
            $( $(#[$vmeta:meta])* $variant:ident = $id:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        $vis enum $name {
            $( $(#[$vmeta])* $variant, )+
        }

        impl $name {
            /// Every variant, in declaration order.
            pub const ALL: [Self; [$($id),+].len()] = [$(Self::$variant),+];
            /// The ids of [`Self::ALL`], in that order (the choice lists).
            pub const IDS: [&'static str; [$($id),+].len()] = [$($id),+];

            /// The id (parameter value, CLI word, file key).
            pub const fn id(self) -> &'static str {
                match self {
                    $( Self::$variant => $id, )+
                }
            }

            /// The variant with id `id`.
            pub fn from_id(id: &str) -> Option<Self> {
                match id {
                    $( $id => Some(Self::$variant), )+
                    _ => None,
                }
            }
        }

        impl $crate::math::IdEnum for $name {
            const NAME: &'static str = stringify!($name);
            const VARIANTS: &'static [Self] = &Self::ALL;
            const NAMES: &'static [&'static str] = &Self::IDS;
            fn name(self) -> &'static str {
                self.id()
            }
            fn parse_id(id: &str) -> Option<Self> {
                Self::from_id(id)
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagonal_of_unit_box() {
        let b = Aabb::from_points(&[DVec3::ZERO, DVec3::ONE]);
        assert!((b.diagonal() - 3f64.sqrt()).abs() < 1e-15);
        assert!(Aabb::EMPTY.is_empty());
        assert_eq!(Aabb::EMPTY.diagonal(), 0.0);
    }
}
