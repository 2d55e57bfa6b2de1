//! Relative differences for tests that compare two computations of one
//! quantity (a law against its reference, f32 against f64).

/// `|a - b| / max(|a|, |b|)`, with the denominator kept above 1e-300 so
/// that two zeros differ by 0.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

/// The largest [`rel`] over the pairs (0 for none).
pub fn worst_rel(pairs: impl IntoIterator<Item = (f64, f64)>) -> f64 {
    pairs.into_iter().fold(0.0, |w, (a, b)| w.max(rel(a, b)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rel_is_symmetric_and_scale_free() {
        assert_eq!(rel(0.0, 0.0), 0.0);
        assert_eq!(rel(1.0, 2.0), 0.5);
        assert_eq!(rel(2.0e9, 1.0e9), rel(1.0e9, 2.0e9));
        assert_eq!(worst_rel([(1.0, 2.0), (1.0, 1.0), (4.0, 3.0)]), 0.5);
        assert_eq!(worst_rel([]), 0.0);
    }
}
