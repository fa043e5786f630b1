//! The colour map of the figures and recordings: a five-stop approximation of viridis.

/// RGB of `x` in [0, 1] (clamped; NaN maps to 0).
pub fn viridis(x: f64) -> [u8; 3] {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [68.0, 1.0, 84.0]),
        (0.25, [59.0, 82.0, 139.0]),
        (0.5, [33.0, 145.0, 140.0]),
        (0.75, [94.0, 201.0, 98.0]),
        (1.0, [253.0, 231.0, 37.0]),
    ];
    let x = if x.is_finite() { x.clamp(0.0, 1.0) } else { 0.0 };
    let k = STOPS.windows(2).position(|w| x <= w[1].0).unwrap_or(3);
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let t = (x - a.0) / (b.0 - a.0);
    std::array::from_fn(|i| (a.1[i] + t * (b.1[i] - a.1[i])).round() as u8)
}

#[cfg(test)]
mod tests {
    #[test]
    fn ends_and_middle_of_the_map() {
        assert_eq!(super::viridis(0.0), [68, 1, 84]);
        assert_eq!(super::viridis(1.0), [253, 231, 37]);
        assert_eq!(super::viridis(0.5), [33, 145, 140]);
        assert_eq!(super::viridis(f64::NAN), [68, 1, 84]);
        assert_eq!(super::viridis(7.0), [253, 231, 37]);
    }
}
