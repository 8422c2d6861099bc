//! The obstacle-avoidance potential m(x) of Eq. 27 and its gradient, Eq. 32.

use shoal_core::{Obstacle, Vec3};

use crate::LawError;

/// m and ∇m for one obstacle at squared distance `d2` along offset `dx = x − O`.
/// Returns `None` inside the collision zone (d ≤ r), where m is undefined.
#[inline]
fn barrier(dx: &Vec3, d2: f64, r2: f64, big_r2: f64) -> Option<(f64, Vec3)> {
    if d2 > big_r2 {
        return Some((0.0, Vec3::zeros()));
    }
    let den = d2 - r2;
    if den <= 0.0 {
        return None;
    }
    let num = big_r2 - d2;
    let ratio = num / den;
    let m = ratio * ratio;
    // ∇m = −4 (R² − r²)(R² − d²) / (d² − r²)³ · (x − O)
    let coef = -4.0 * (big_r2 - r2) * num / (den * den * den);
    Some((m, coef * dx))
}

/// m(x) and ∇m(x) for a single obstacle (Eqs. 27 and 32); an error inside the collision zone.
///
/// ```
/// use shoal_core::{Obstacle, ObstacleId, Vec3};
/// let o = Obstacle::new(ObstacleId::new("o"), Vec3::zeros(), 1.0, 2.0);
/// // On the diagnostic boundary m and ∇m vanish (C¹ continuity, the paper's proof of Thm 1).
/// let (m, g) = shoal_law::barrier_one(&o, &Vec3::new(2.0, 0.0, 0.0)).unwrap();
/// assert_eq!((m, g.norm()), (0.0, 0.0));
/// // At d² = 2.5: m = ((4 − 2.5)/(2.5 − 1))² = 1.
/// let (m, _) = shoal_law::barrier_one(&o, &Vec3::new(2.5f64.sqrt(), 0.0, 0.0)).unwrap();
/// assert!((m - 1.0).abs() < 1e-12);
/// assert!(shoal_law::barrier_one(&o, &Vec3::new(0.9, 0.0, 0.0)).is_err());
/// ```
pub fn barrier_one(obstacle: &Obstacle, x: &Vec3) -> Result<(f64, Vec3), LawError> {
    let dx = x - obstacle.centre;
    let d2 = dx.norm_squared();
    let r = obstacle.collision_radius;
    let big_r = obstacle.diagnostic_radius;
    barrier(&dx, d2, r * r, big_r * big_r).ok_or(LawError::InsideCollisionZone {
        vehicle: usize::MAX,
        obstacle: usize::MAX,
        distance: d2.sqrt(),
        radius: r,
    })
}

#[derive(Debug, Clone, Copy)]
struct Sphere {
    centre: Vec3,
    r2: f64,
    big_r2: f64,
    index: usize,
}

/// The obstacles that are present, prepared for fast evaluation of g'(X).
///
/// Indices reported in errors are indices into the slice the field was built from.
#[derive(Debug, Clone, Default)]
pub struct ObstacleField {
    spheres: Vec<Sphere>,
    lo: Vec3,
    hi: Vec3,
}

impl ObstacleField {
    /// The field of the obstacles in `all` that are present at time `t`.
    pub fn active_at(all: &[Obstacle], t: f64) -> Self {
        Self::from_iter(all.iter().enumerate().filter(|(_, o)| o.is_present(t)))
    }

    /// The field of every obstacle in `all`, whatever its appear time.
    pub fn all(all: &[Obstacle]) -> Self {
        Self::from_iter(all.iter().enumerate())
    }

    fn from_iter<'a>(it: impl Iterator<Item = (usize, &'a Obstacle)>) -> Self {
        let spheres: Vec<Sphere> = it
            .map(|(index, o)| Sphere {
                centre: o.centre,
                r2: o.collision_radius * o.collision_radius,
                big_r2: o.diagnostic_radius * o.diagnostic_radius,
                index,
            })
            .collect();
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for s in &spheres {
            let big_r = s.big_r2.sqrt();
            lo = lo.inf(&(s.centre - Vec3::repeat(big_r)));
            hi = hi.sup(&(s.centre + Vec3::repeat(big_r)));
        }
        Self { spheres, lo, hi }
    }

    /// Number of obstacles in the field.
    pub fn len(&self) -> usize {
        self.spheres.len()
    }

    /// Whether the field has no obstacles.
    pub fn is_empty(&self) -> bool {
        self.spheres.is_empty()
    }

    /// m(x) summed over obstacles and its gradient; by A2 at most one term is non-zero.
    /// `vehicle` is only used to label an error.
    #[inline]
    pub fn potential(&self, vehicle: usize, x: &Vec3) -> Result<(f64, Vec3), LawError> {
        let outside = x.x < self.lo.x
            || x.y < self.lo.y
            || x.z < self.lo.z
            || x.x > self.hi.x
            || x.y > self.hi.y
            || x.z > self.hi.z;
        if outside {
            return Ok((0.0, Vec3::zeros()));
        }
        let mut m = 0.0;
        let mut grad = Vec3::zeros();
        for s in &self.spheres {
            let dx = x - s.centre;
            let d2 = dx.norm_squared();
            match barrier(&dx, d2, s.r2, s.big_r2) {
                Some((mj, gj)) => {
                    m += mj;
                    grad += gj;
                }
                None => {
                    return Err(LawError::InsideCollisionZone {
                        vehicle,
                        obstacle: s.index,
                        distance: d2.sqrt(),
                        radius: s.r2.sqrt(),
                    });
                }
            }
        }
        Ok((m, grad))
    }
}
