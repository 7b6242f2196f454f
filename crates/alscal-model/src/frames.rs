//! Frames as types (docs/model.md section 2, seed Table 1).
//!
//! A [`Vector<F>`] is a 3-vector whose components are expressed in frame `F`; a
//! [`Rotation<A, B>`] maps components in frame `A` to frame `B` (`v_B = R_AB v_A`, the
//! seed's convention). Multiplying a rotation by a vector of another frame, or chaining
//! rotations whose frames do not meet, does not compile:
//!
//! ```compile_fail
//! use alscal_model::frames::{Body, Ned, Ecef, Rotation, Vector};
//! let r_ng: Rotation<Body, Ned> = Rotation::identity();
//! let v: Vector<Ecef> = Vector::new(1.0, 0.0, 0.0);
//! let _ = r_ng * v; // an ECEF vector cannot be rotated from the body frame
//! ```
//!
//! What the types cannot catch: the body frame moves, so `R_NG` is a value per epoch,
//! not a type; the local-level frame `G` belongs to one trajectory point. Those are the
//! caller's to keep straight, and the georeferencing code does it in one place.

use core::fmt;
use core::marker::PhantomData;
use core::ops::{Add, Mul, Neg, Sub};
use nalgebra::{Matrix3, Vector3};

/// A coordinate frame of the model.
pub trait Frame: Copy + Clone + fmt::Debug + Send + Sync + 'static {
    /// The frame's code in the seed's Table 1 (or a short name for frames the seed lacks).
    const CODE: &'static str;
}

macro_rules! frame {
    ($(#[$m:meta])* $name:ident, $code:literal) => {
        $(#[$m])*
        #[derive(Copy, Clone, Debug, PartialEq, Eq)]
        pub struct $name;
        impl Frame for $name {
            const CODE: &'static str = $code;
        }
    };
}

frame!(
    /// Scanner emission frame `0`: z along the emitted pulse.
    Emission,
    "0"
);
frame!(
    /// Scanner frame `L`: x along flight, y-z the scan plane, z the zero-scan-angle direction.
    Scanner,
    "L"
);
frame!(
    /// INS / body frame `N`: x forward, y right (starboard), z down (FRD).
    Body,
    "N"
);
frame!(
    /// Local level at the trajectory point `G`: x north, y east, z down (NED).
    Ned,
    "G"
);
frame!(
    /// WGS84 Earth-centred, Earth-fixed frame `W`, metres.
    Ecef,
    "W"
);
frame!(
    /// Local east/north/up at a point: the frame in which displacements are reported (docs/model.md section 5).
    Enu,
    "ENU"
);

/// A 3-vector with components in frame `F`.
#[derive(Copy, Clone, PartialEq)]
pub struct Vector<F: Frame> {
    /// The components.
    pub v: Vector3<f64>,
    _frame: PhantomData<F>,
}

impl<F: Frame> fmt::Debug for Vector<F> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Vector<{}>({}, {}, {})", F::CODE, self.v.x, self.v.y, self.v.z)
    }
}

impl<F: Frame> Vector<F> {
    /// A vector from its three components in frame `F`.
    #[inline]
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Self {
            v: Vector3::new(x, y, z),
            _frame: PhantomData,
        }
    }
    /// A vector from an array of components in frame `F`.
    #[inline]
    pub const fn from_array(a: [f64; 3]) -> Self {
        Self::new(a[0], a[1], a[2])
    }
    /// Wraps raw components that the caller knows to be in frame `F`.
    #[inline]
    pub const fn from_raw(v: Vector3<f64>) -> Self {
        Self { v, _frame: PhantomData }
    }
    /// The zero vector.
    #[inline]
    pub fn zeros() -> Self {
        Self::new(0.0, 0.0, 0.0)
    }
    /// The components as an array.
    #[inline]
    pub fn to_array(&self) -> [f64; 3] {
        [self.v.x, self.v.y, self.v.z]
    }
    /// Euclidean length.
    #[inline]
    pub fn norm(&self) -> f64 {
        self.v.norm()
    }
    /// Scalar product with another vector of the same frame.
    #[inline]
    pub fn dot(&self, other: &Self) -> f64 {
        self.v.dot(&other.v)
    }
}

impl<F: Frame> Add for Vector<F> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self::from_raw(self.v + o.v)
    }
}
impl<F: Frame> Sub for Vector<F> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        Self::from_raw(self.v - o.v)
    }
}
impl<F: Frame> Neg for Vector<F> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self::from_raw(-self.v)
    }
}
impl<F: Frame> Mul<f64> for Vector<F> {
    type Output = Self;
    #[inline]
    fn mul(self, s: f64) -> Self {
        Self::from_raw(self.v * s)
    }
}

/// A rotation taking components in frame `A` to components in frame `B` (`R_AB`).
#[derive(Copy, Clone, PartialEq)]
pub struct Rotation<A: Frame, B: Frame> {
    /// The 3x3 orthonormal matrix.
    pub m: Matrix3<f64>,
    _frames: PhantomData<(A, B)>,
}

impl<A: Frame, B: Frame> fmt::Debug for Rotation<A, B> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Rotation<{} -> {}>{:?}", A::CODE, B::CODE, self.m)
    }
}

impl<A: Frame, B: Frame> Rotation<A, B> {
    /// Wraps a matrix that the caller knows to map frame `A` to frame `B`.
    #[inline]
    pub const fn from_matrix(m: Matrix3<f64>) -> Self {
        Self {
            m,
            _frames: PhantomData,
        }
    }
    /// The identity (frames `A` and `B` aligned).
    #[inline]
    pub fn identity() -> Self {
        Self::from_matrix(Matrix3::identity())
    }
    /// The inverse rotation `R_BA = R_ABᵀ`.
    #[inline]
    pub fn inverse(&self) -> Rotation<B, A> {
        Rotation::from_matrix(self.m.transpose())
    }
}

impl<A: Frame, B: Frame> Mul<Vector<A>> for Rotation<A, B> {
    type Output = Vector<B>;
    #[inline]
    fn mul(self, v: Vector<A>) -> Vector<B> {
        Vector::from_raw(self.m * v.v)
    }
}

impl<A: Frame, B: Frame, C: Frame> Mul<Rotation<A, B>> for Rotation<B, C> {
    type Output = Rotation<A, C>;
    #[inline]
    fn mul(self, r: Rotation<A, B>) -> Rotation<A, C> {
        Rotation::from_matrix(self.m * r.m)
    }
}
