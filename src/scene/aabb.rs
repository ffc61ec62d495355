use glam::Vec3;

/// Axis-aligned box. The empty box has min = +∞, max = −∞, so that
/// extending it by any point gives that point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// The smallest corner.
    pub min: Vec3,
    /// The largest corner.
    pub max: Vec3,
}

impl Default for Aabb {
    fn default() -> Self {
        Self::empty()
    }
}

impl Aabb {
    /// The box of no point.
    pub fn empty() -> Self {
        Aabb { min: Vec3::splat(f32::INFINITY), max: Vec3::splat(f32::NEG_INFINITY) }
    }

    /// The smallest box holding every point.
    pub fn from_points(points: impl IntoIterator<Item = Vec3>) -> Self {
        let mut b = Self::empty();
        for p in points {
            b.extend(p);
        }
        b
    }

    /// Whether the box holds no point.
    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    /// Grows the box to hold `p`.
    pub fn extend(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// The smallest box holding both.
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb { min: self.min.min(other.min), max: self.max.max(other.max) }
    }

    /// Zero for an empty box, so callers never see ±∞ arithmetic.
    pub fn center(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            (self.min + self.max) * 0.5
        }
    }

    /// Size along each axis; zero for an empty box.
    pub fn extent(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            self.max - self.min
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_extend_union() {
        let e = Aabb::empty();
        assert!(e.is_empty());
        assert_eq!(e.center(), Vec3::ZERO);
        assert_eq!(e.extent(), Vec3::ZERO);
        let mut a = e;
        a.extend(Vec3::new(1.0, 2.0, 3.0));
        assert!(!a.is_empty());
        assert_eq!(a.extent(), Vec3::ZERO);
        a.extend(Vec3::new(-1.0, 4.0, 3.0));
        assert_eq!(a.min, Vec3::new(-1.0, 2.0, 3.0));
        assert_eq!(a.max, Vec3::new(1.0, 4.0, 3.0));
        assert_eq!(a.center(), Vec3::new(0.0, 3.0, 3.0));
        assert_eq!(e.union(&a), a);
        let b = Aabb::from_points([Vec3::splat(5.0)]);
        let u = a.union(&b);
        assert_eq!((u.min, u.max), (Vec3::new(-1.0, 2.0, 3.0), Vec3::splat(5.0)));
    }
}
