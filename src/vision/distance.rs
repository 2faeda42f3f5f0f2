//! Distance to the largest object from the two cameras, paper eq. (1): d = m / (1 - x1/x2),
//! where m is the distance the UAV moved between the two views and x1, x2 the object's
//! image extents (or offsets from the principal point) in them.

/// Why no distance can be given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DistanceError {
    /// x1 = x2: the object did not change in the image, so it is at infinity (or the
    /// measurements are degenerate).
    NoParallax,
    /// x2 = 0: the ratio is undefined.
    ZeroExtent,
    /// A non-finite input.
    NotFinite,
}

impl std::error::Error for DistanceError {}

impl std::fmt::Display for DistanceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DistanceError::NoParallax => write!(f, "x1 = x2: no parallax, the distance is unbounded"),
            DistanceError::ZeroExtent => write!(f, "x2 = 0: the ratio x1/x2 is undefined"),
            DistanceError::NotFinite => write!(f, "the measurements must be finite numbers"),
        }
    }
}

/// d = m / (1 - x1/x2).
pub fn distance(m: f64, x1: f64, x2: f64) -> Result<f64, DistanceError> {
    if !(m.is_finite() && x1.is_finite() && x2.is_finite()) {
        return Err(DistanceError::NotFinite);
    }
    if x2 == 0.0 {
        return Err(DistanceError::ZeroExtent);
    }
    if x1 == x2 {
        return Err(DistanceError::NoParallax);
    }
    Ok(m / (1.0 - x1 / x2))
}
