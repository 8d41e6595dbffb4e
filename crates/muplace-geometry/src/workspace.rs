//! Effective workspaces: union of `add` parts minus union of `subtract` parts.

use nalgebra::UnitQuaternion;

use crate::{GeometryError, Point, Shape, Vector};

/// Whether a part adds volume to the EW or hollows it out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// The part is added (union).
    #[default]
    Add,
    /// The part is removed from the union of every added part (a hollow).
    Subtract,
}

/// One solid of the EW, placed in the EW frame: `p_ew = R·p_part + position`.
#[derive(Debug, Clone)]
pub struct Part {
    /// The named sub-workspace the part belongs to.
    pub name: String,
    /// The solid.
    pub shape: Shape,
    /// Where the part's origin lies in the EW frame, mm.
    pub position: Vector,
    /// The part's turn about its origin.
    pub rotation: UnitQuaternion<f64>,
    /// Add or subtract.
    pub mode: Mode,
}

impl Part {
    /// A part at `position_mm`, turned by `rotation`.
    ///
    /// ```
    /// use muplace_geometry::{Mode, Part, Shape};
    /// let part = Part::new("ew", Shape::sphere(10.0)?, [0.0, 5.0, 0.0], nalgebra::UnitQuaternion::identity(), Mode::Add);
    /// assert!(part.contains(&nalgebra::Point3::new(0.0, 14.0, 0.0)));
    /// # Ok::<(), muplace_geometry::GeometryError>(())
    /// ```
    #[must_use]
    pub fn new(name: &str, shape: Shape, position_mm: [f64; 3], rotation: UnitQuaternion<f64>, mode: Mode) -> Self {
        Self { name: name.to_owned(), shape, position: Vector::from(position_mm), rotation, mode }
    }

    /// Whether an EW-frame point lies inside the part.
    #[inline]
    #[must_use]
    pub fn contains(&self, p: &Point) -> bool {
        let local = self.rotation.inverse_transform_vector(&(p.coords - self.position));
        self.shape.contains(&Point::from(local))
    }

    /// The part's bounding box in the EW frame.
    #[must_use]
    pub fn bounds(&self) -> (Point, Point) {
        let (lo, hi) = self.shape.local_bounds();
        let mut out_lo = Point::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut out_hi = -out_lo;
        for corner in 0..8 {
            let c = Vector::new(
                if corner & 1 == 0 { lo.x } else { hi.x },
                if corner & 2 == 0 { lo.y } else { hi.y },
                if corner & 4 == 0 { lo.z } else { hi.z },
            );
            let p = Point::from(self.rotation * c + self.position);
            out_lo = out_lo.inf(&p);
            out_hi = out_hi.sup(&p);
        }
        (out_lo, out_hi)
    }
}

/// The most named sub-workspaces an EW may have (one bit each in a sample's membership mask).
pub const MAX_NAMES: usize = 64;

/// The effective workspace of a task: the union of its `add` parts minus the union of its `subtract` parts.
#[derive(Debug, Clone)]
pub struct EffectiveWorkspace {
    parts: Vec<Part>,
    names: Vec<String>,
    /// For each part, the index of its name in `names` (subtracted parts keep theirs for reporting).
    name_of_part: Vec<usize>,
}

impl EffectiveWorkspace {
    /// An EW from its parts.
    ///
    /// ```
    /// use muplace_geometry::{EffectiveWorkspace, Mode, Part, Shape};
    /// let id = nalgebra::UnitQuaternion::identity();
    /// let ew = EffectiveWorkspace::new(vec![
    ///     Part::new("ew", Shape::cuboid([10.0; 3])?, [0.0; 3], id, Mode::Add),
    ///     Part::new("ew", Shape::sphere(2.0)?, [0.0; 3], id, Mode::Subtract),
    /// ])?;
    /// assert!(!ew.contains(&nalgebra::Point3::origin()));
    /// assert!(ew.contains(&nalgebra::Point3::new(4.0, 0.0, 0.0)));
    /// # Ok::<(), muplace_geometry::GeometryError>(())
    /// ```
    ///
    /// # Errors
    /// [`GeometryError::NoParts`] without an added part, [`GeometryError::TooManyNames`] past [`MAX_NAMES`].
    pub fn new(parts: Vec<Part>) -> Result<Self, GeometryError> {
        if !parts.iter().any(|p| p.mode == Mode::Add) {
            return Err(GeometryError::NoParts);
        }
        let mut names: Vec<String> = Vec::new();
        let mut name_of_part = Vec::with_capacity(parts.len());
        for part in &parts {
            let index = names.iter().position(|n| *n == part.name).unwrap_or_else(|| {
                names.push(part.name.clone());
                names.len() - 1
            });
            name_of_part.push(index);
        }
        // Names that only subtract report nothing of their own: keep only names with an added part.
        if names.len() > MAX_NAMES {
            return Err(GeometryError::TooManyNames { count: names.len(), max: MAX_NAMES });
        }
        Ok(Self { parts, names, name_of_part })
    }

    /// The parts, in spec order.
    #[must_use]
    pub fn parts(&self) -> &[Part] {
        &self.parts
    }

    /// The named sub-workspaces that have at least one added part, in order of first appearance.
    #[must_use]
    pub fn names(&self) -> Vec<&str> {
        (0..self.names.len())
            .filter(|&k| self.parts.iter().zip(&self.name_of_part).any(|(p, &n)| n == k && p.mode == Mode::Add))
            .map(|k| self.names[k].as_str())
            .collect()
    }

    /// The bit mask of the named sub-workspaces containing `p` (bit k for the k-th entry of the internal name
    /// list), or 0 when `p` is outside the EW.
    #[inline]
    #[must_use]
    pub(crate) fn membership(&self, p: &Point) -> u64 {
        let mut mask = 0u64;
        for (part, &name) in self.parts.iter().zip(&self.name_of_part) {
            match part.mode {
                Mode::Subtract if part.contains(p) => return 0,
                Mode::Add if mask & (1 << name) == 0 && part.contains(p) => mask |= 1 << name,
                _ => {}
            }
        }
        mask
    }

    /// All internal names (including subtract-only ones), indexed as in the membership masks.
    pub(crate) fn all_names(&self) -> &[String] {
        &self.names
    }

    /// Whether an EW-frame point lies in the EW.
    #[must_use]
    pub fn contains(&self, p: &Point) -> bool {
        self.membership(p) != 0
    }

    /// The bounding box of the added parts, EW frame.
    #[must_use]
    pub fn bounds(&self) -> (Point, Point) {
        let mut lo = Point::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        for part in self.parts.iter().filter(|p| p.mode == Mode::Add) {
            let (a, b) = part.bounds();
            lo = lo.inf(&a);
            hi = hi.sup(&b);
        }
        (lo, hi)
    }

    /// The sum of the added parts' volumes: an upper bound of the EW's volume, mm³.
    #[must_use]
    pub fn added_volume(&self) -> f64 {
        self.parts.iter().filter(|p| p.mode == Mode::Add).map(|p| p.shape.volume()).sum()
    }
}
