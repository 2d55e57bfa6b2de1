use super::*;
use proptest::prelude::*;
use std::vec::Vec;

/// Excitation with many reversals of every amplitude: a decaying
/// sinusoid around `mid` plus a slow sweep.
fn excitation(n: usize, mid: f64, amp: f64) -> Vec<f64> {
    (0..n)
        .map(|k| {
            let t = k as f64 / n as f64;
            mid + amp * (1.0 - 0.9 * t) * (40.0 * t * core::f64::consts::TAU).sin()
                + 0.1 * amp * (3.0 * t * core::f64::consts::TAU).sin()
        })
        .collect()
}

/// [`excitation`]`(n, mid, amp)` and the output along it of the PI with
/// thresholds `r` and weights `w`, from rest.
fn pi_data<const N: usize>(
    r: SVector<f64, N>,
    w: SVector<f64, N>,
    n: usize,
    mid: f64,
    amp: f64,
) -> (Vec<f64>, Vec<f64>) {
    let mut pi = Pi::new(PiParams::at_rest(r, w)).unwrap();
    let xs = excitation(n, mid, amp);
    let ys = xs.iter().map(|&x| pi.update(x)).collect();
    (xs, ys)
}

/// [`excitation`]`(n, mid, amp)` and the output along it of the MPI model
/// with parameters `p`.
fn mpi_data<const N: usize, const M: usize>(
    p: MpiParams<f64, N, M>,
    n: usize,
    mid: f64,
    amp: f64,
) -> (Vec<f64>, Vec<f64>) {
    let mut mpi = Mpi::new(p).unwrap();
    let xs = excitation(n, mid, amp);
    let zs = xs.iter().map(|&x| mpi.forward(x)).collect();
    (xs, zs)
}

#[test]
fn nnls_small_reference() {
    // min |A x - b|^2, x >= 0. Unconstrained optimum (1, -1); with
    // x1 = 0: x0 = (a0.b)/(a0.a0) = (2 - 1)/5 = 0.2, and the gradient of
    // x1, a1.(b - a0 x0) = -1.8, is negative.
    let a = SMatrix::<f64, 2, 2>::new(2.0, 1.0, 1.0, 2.0);
    let b = SVector::<f64, 2>::new(1.0, -1.0);
    let (x, _) = nnls(&a, &b, 50).unwrap();
    assert!((x[0] - 0.2).abs() < 1e-15 && x[1] == 0.0, "{x:?}");
    // Identical columns: one takes the whole weight, exact fit.
    let a = SMatrix::<f64, 2, 2>::new(1.0, 1.0, 2.0, 2.0);
    let b = SVector::<f64, 2>::new(3.0, 6.0);
    let (x, _) = nnls(&a, &b, 50).unwrap();
    assert!((x[0] + x[1] - 3.0).abs() < 1e-14 && (x[0] == 0.0 || x[1] == 0.0));
    // A zero matrix has a zero gradient: x = 0.
    let (x, it) = nnls(&SMatrix::<f64, 2, 2>::zeros(), &b, 50).unwrap();
    assert_eq!((x, it), (SVector::zeros(), 0));
}

#[test]
fn accumulator_matches_direct_least_squares_and_merges() {
    // Random data; the QR accumulator's solution and SSE agree with the
    // normal-equation solution computed here in closed form.
    let mut acc = LsqAccumulator::<f64, 3>::new();
    let mut part = [LsqAccumulator::<f64, 3>::new(), LsqAccumulator::new()];
    let mut ata = SMatrix::<f64, 3, 3>::zeros();
    let mut atb = SVector::<f64, 3>::zeros();
    let mut tt = 0.0;
    for k in 0..200 {
        let t = k as f64;
        let phi = SVector::<f64, 3>::new((0.1 * t).sin(), (0.37 * t).cos(), 1.0);
        let y = 2.0 * phi[0] + 0.5 * phi[1] + 1.5 + 0.1 * (1.3 * t).sin();
        acc.push(&phi, y);
        part[k % 2].push(&phi, y);
        ata += phi * phi.transpose();
        atb += phi * y;
        tt += y * y;
    }
    let direct = ata.cholesky().unwrap().solve(&atb);
    // The unconstrained optimum is positive, so w >= 0 is inactive.
    assert!(direct.iter().all(|&w| w > 0.1));
    let opts = FitOptions::default();
    let fit = acc.solve(&opts).unwrap();
    assert!((fit.weights - direct).norm() < 1e-12);
    let sse = tt - 2.0 * direct.dot(&atb) + direct.dot(&(ata * direct));
    assert!((acc.sse(&direct) - sse).abs() < 1e-9 * sse);
    let mut merged = part[0];
    merged.merge(&part[1]);
    assert_eq!(merged.count(), 200);
    assert!((merged.solve(&opts).unwrap().weights - direct).norm() < 1e-12);
}

proptest! {
    /// KKT conditions of the NNLS solution for random problems:
    /// x >= 0, gradient g = A^T (b - A x) <= tol where x = 0, ~0 where x > 0.
    #[test]
    fn nnls_satisfies_kkt(
        m in proptest::collection::vec(-2.0f64..2.0, 25),
        b in proptest::collection::vec(-5.0f64..5.0, 5),
    ) {
        let a = SMatrix::<f64, 5, 5>::from_iterator(m) + SMatrix::<f64, 5, 5>::identity() * 0.1;
        let b = SVector::<f64, 5>::from_iterator(b);
        let (x, _) = nnls(&a, &b, 100).unwrap();
        let g = a.tr_mul(&(b - a * x));
        for i in 0..5 {
            prop_assert!(x[i] >= 0.0);
            if x[i] > 0.0 {
                prop_assert!(g[i].abs() < 1e-9, "g[{}] = {}", i, g[i]);
            } else {
                prop_assert!(g[i] < 1e-9);
            }
        }
    }
}

#[test]
fn play_fit_recovers_pi_weights() {
    let r = SVector::<f64, 5>::from([0.0, 0.5, 1.5, 3.0, 6.0]);
    let w = SVector::<f64, 5>::from([0.4, 0.8, 0.3, 0.6, 0.2]);
    let (xs, ys) = pi_data(r, w, 4000, 5.0, 12.0);
    let mut fit = PlayWeightFit::at_rest(r).unwrap();
    assert_eq!(fit.push_slice(&xs, &ys), xs.len());
    let res = fit.solve(&FitOptions::default()).unwrap();
    for i in 0..5 {
        assert!((res.weights[i] - w[i]).abs() < 1e-8, "{:?}", res.weights);
    }
    assert!(res.rmse < 1e-9, "{}", res.rmse);
    assert_eq!(res.samples, 4000);
}

#[test]
fn cumulative_constraint_allows_negative_weights() {
    let r = SVector::<f64, 4>::from([0.0, 1.0, 2.0, 4.0]);
    let w = SVector::<f64, 4>::from([1.0, -0.4, 0.5, -0.3]);
    let (xs, ys) = pi_data(r, w, 3000, 0.0, 10.0);
    let mut fit = PlayWeightFit::at_rest(r).unwrap();
    fit.push_slice(&xs, &ys);
    let cum = FitOptions {
        constraint: WeightConstraint::CumulativeNonNegative,
        lower: 0.01,
        ..FitOptions::default()
    };
    let res = fit.solve(&cum).unwrap();
    for i in 0..4 {
        assert!((res.weights[i] - w[i]).abs() < 1e-8);
    }
    // Plain non-negativity cannot represent them: positive residual,
    // every weight on or above the bound, and the bound is active.
    let nn = fit.solve(&FitOptions::default()).unwrap();
    assert!(nn.rmse > 1e-3);
    assert!(nn.weights.iter().all(|&v| v >= 0.0));
    assert!(nn.weights.iter().any(|&v| v == 0.0));
    // The reported RMSE matches a direct forward pass.
    let mut pi_nn = Pi::build(PiParams::at_rest(r, nn.weights));
    let sse: f64 = xs
        .iter()
        .zip(&ys)
        .map(|(&x, &y)| (pi_nn.update(x) - y).powi(2))
        .sum();
    let direct = (sse / xs.len() as f64).sqrt();
    assert!((direct - nn.rmse).abs() < 1e-6 * direct);
}

#[test]
fn lower_bound_is_respected_and_makes_a_valid_model() {
    // Data of a model whose last operator is unexcited (r = 100 beyond
    // the input range): its weight goes to the bound.
    let r = SVector::<f64, 3>::from([0.0, 1.0, 100.0]);
    let w = SVector::<f64, 3>::from([0.5, 0.5, 0.7]);
    let (xs, ys) = pi_data(r, w, 1000, 0.0, 5.0);
    let mut fit = PlayWeightFit::at_rest(r).unwrap();
    fit.push_slice(&xs, &ys);
    let opts = FitOptions {
        lower: 0.05,
        ..FitOptions::default()
    };
    let res = fit.solve(&opts).unwrap();
    assert!((res.weights[0] - 0.5).abs() < 1e-8);
    assert!((res.weights[1] - 0.5).abs() < 1e-8);
    assert!((res.weights[2] - 0.05).abs() < 1e-12);
    assert!(Pi::new(PiParams::at_rest(r, res.weights)).is_ok());
}

/// Table II's deadzone thresholds 7 and 8 are equal (45.17): identical
/// regressors, only their sum is identifiable. Every other weight must
/// match to `tol`, including the nearly collinear neighbours
/// (45.16; 38.28 and 38.35).
fn assert_table2_deadzone_weights(got: &SVector<f64, 10>, want: &SVector<f64, 10>, tol: f64) {
    for i in [0, 1, 2, 3, 4, 5, 6, 9] {
        assert!((got[i] - want[i]).abs() < tol, "{i}: {got:?}");
    }
    assert!(
        ((got[7] + got[8]) - (want[7] + want[8])).abs() < tol,
        "{got:?}"
    );
}

#[test]
fn table2_deadzone_and_play_weights_recovered() {
    let p = MpiParams::<f64, 10, 10>::soft_table2_kpa_deg();
    let (xs, zs) = mpi_data(p, 20000, 32.0, 32.0);
    // Deadzone weights given the play part.
    let mut pi = Pi::new(PiParams {
        r: p.r_h,
        w: p.w_h,
        y0: p.y0,
    })
    .unwrap();
    let mut df = DeadzoneWeightFit::new(p.d).unwrap();
    for (x, z) in xs.iter().zip(&zs) {
        df.push(pi.update(*x), *z);
    }
    let res = df.solve(&FitOptions::default()).unwrap();
    assert_table2_deadzone_weights(&res.weights, &p.w_d, 1e-9);
    assert!(res.weights[7] >= 0.0 && res.weights[8] >= 0.0);
    assert!(res.rmse < 1e-9, "{}", res.rmse);
    // Play weights given the deadzone part.
    let dz_inv = Deadzone::new(DeadzoneParams { d: p.d, w: p.w_d })
        .unwrap()
        .inverse();
    let mut pf = PlayWeightFit::at_rest(p.r_h).unwrap();
    for (x, z) in xs.iter().zip(&zs) {
        pf.push_mpi(*x, *z, &dz_inv);
    }
    let res = pf.solve(&FitOptions::default()).unwrap();
    for i in 0..10 {
        assert!(
            (res.weights[i] - p.w_h[i]).abs() < 1e-7,
            "{i}: {:?}",
            res.weights
        );
    }
}

#[test]
fn alternating_fit_improves_and_has_the_true_model_as_fixed_point() {
    let p = MpiParams::<f64, 10, 10>::soft_table2_kpa_deg();
    let (xs, zs) = mpi_data(p, 4000, 32.0, 32.0);
    let opts = FitOptions {
        lower: 1e-3,
        ..FitOptions::default()
    };
    // From the identity deadzone: the best RMSE never increases with
    // more rounds and falls well below the plain PI fit of round 1.
    let mut neutral = p;
    neutral.w_d = SVector::zeros();
    neutral.w_d[0] = 1.0;
    let mut last = f64::INFINITY;
    let mut first = 0.0;
    for rounds in [1, 4, 30] {
        let f = fit_mpi_alternating(&xs, &zs, &neutral, &opts, rounds).unwrap();
        assert!(f.rmse <= last);
        assert!(f.params.validate().is_ok());
        if rounds == 1 {
            first = f.rmse;
        }
        last = f.rmse;
    }
    assert!(last < 0.2 * first, "{last} vs {first}");
    // The true deadzone weights with a wrong play part: one round lands
    // on the true model (it is a fixed point of the scheme).
    let mut near = p;
    near.w_h = SVector::from_element(0.3);
    let f = fit_mpi_alternating(&xs, &zs, &near, &opts, 3).unwrap();
    assert!(f.rmse < 1e-6, "{}", f.rmse);
    for i in 0..10 {
        assert!((f.params.w_h[i] - p.w_h[i]).abs() < 1e-7);
    }
    assert_table2_deadzone_weights(&f.params.w_d, &p.w_d, 1e-7);
    // An invalid start is refused with its field.
    let mut bad = p;
    bad.w_d[0] = 0.0;
    assert_eq!(
        fit_mpi_alternating(&xs, &zs, &bad, &opts, 1),
        Err(FitError::Config(ConfigError::new(
            "w_d",
            ErrorKind::NotPositive
        )))
    );
}

#[test]
fn errors_and_skipped_samples() {
    let r = SVector::<f64, 2>::from([0.0, 1.0]);
    let fit = PlayWeightFit::at_rest(r).unwrap();
    assert_eq!(fit.solve(&FitOptions::default()), Err(FitError::NoSamples));
    let mut fit = fit;
    assert!(!fit.push(f64::NAN, 1.0));
    assert!(!fit.push(1.0, f64::NAN));
    assert!(fit.push(2.0, 1.0));
    assert_eq!(fit.accumulator().skipped(), 2);
    assert_eq!(fit.accumulator().count(), 1);
    let bad = FitOptions {
        ridge: -1.0,
        ..FitOptions::default()
    };
    assert_eq!(
        fit.solve(&bad),
        Err(FitError::Config(ConfigError::new(
            "ridge",
            ErrorKind::Negative
        )))
    );
    assert_eq!(
        PlayWeightFit::<f64, 2>::at_rest(SVector::from([1.0, 2.0])).unwrap_err(),
        ConfigError::new("r", ErrorKind::OutOfRange)
    );
    let start = MpiParams::<f64, 2, 1> {
        r_h: r,
        w_h: SVector::from([1.0, 1.0]),
        y0: SVector::zeros(),
        d: SVector::zeros(),
        w_d: SVector::from([1.0]),
    };
    assert_eq!(
        fit_mpi_alternating(&[1.0], &[1.0], &start, &FitOptions::default(), 0),
        Err(FitError::Config(ConfigError::new(
            "rounds",
            ErrorKind::NotPositive
        )))
    );
    assert_eq!(
        fit_mpi_alternating(&[f64::NAN], &[1.0], &start, &FitOptions::default(), 1),
        Err(FitError::NoSamples)
    );
    assert_eq!(
        nnls(
            &SMatrix::<f64, 2, 2>::zeros(),
            &SVector::<f64, 2>::new(f64::NAN, 0.0),
            10
        ),
        Err(FitError::NotFinite)
    );
}
