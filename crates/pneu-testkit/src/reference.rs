//! Laws written out directly from the papers, independent of the
//! implementations the tests check against them.

/// The piecewise form shared by the ISO 6358 law (SOFT eq. 1a-1b) and
/// the orifice law (SYNC eq. 5-6), at pressure ratio `r = p_down / p_up`:
/// `choked` up to the critical ratio `b`, `subsonic(r)` up to the laminar
/// ratio `l`, from there a straight line to 0 at `r = 1`, and 0 above.
pub fn choked_subsonic_laminar(
    r: f64,
    b: f64,
    l: f64,
    choked: f64,
    subsonic: impl Fn(f64) -> f64,
) -> f64 {
    if r <= b {
        choked
    } else if r <= l {
        subsonic(r)
    } else if r < 1.0 {
        subsonic(l) * (1.0 - r) / (1.0 - l)
    } else {
        0.0
    }
}

/// The ISO 6358 flow function (SOFT eq. 1a-1b) at pressure ratio `r`,
/// critical ratio `b`, exponent `m` and laminar ratio `l`
/// ([`choked_subsonic_laminar`] with 1 when choked and
/// `(1 - ((r - b) / (1 - b))^2)^m` when subsonic).
pub fn iso6358_flow_function(r: f64, b: f64, m: f64, l: f64) -> f64 {
    let ell = |r: f64| (1.0 - ((r - b) / (1.0 - b)).powi(2)).powf(m);
    choked_subsonic_laminar(r, b, l, 1.0, ell)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iso6358_flow_function_branches() {
        assert_eq!(iso6358_flow_function(0.2, 0.3, 0.5, 1.0), 1.0);
        assert_eq!(iso6358_flow_function(1.0, 0.3, 0.5, 0.99), 0.0);
        // r = 0.5, ((0.5 - 0.3) / 0.7)^2 = 0.04 / 0.49.
        let f = iso6358_flow_function(0.5, 0.3, 0.5, 1.0);
        assert!((f - (1.0f64 - 0.04 / 0.49).sqrt()).abs() < 1e-15);
        // Halfway along the laminar line: half the value at l.
        let at_l = iso6358_flow_function(0.99, 0.3, 0.5, 0.99);
        let mid = iso6358_flow_function(0.995, 0.3, 0.5, 0.99);
        assert!((mid - 0.5 * at_l).abs() < 1e-12);
    }
}
