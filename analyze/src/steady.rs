//! The steady-state window and the statistical errors.
//!
//! Window: the start of shearing (the `RotationStarted` event) plus the initial transient,
//! found by the MSER rule (White 1997, "marginal standard error rule") applied to the run's
//! diagnostics series (kinetic energy and contact count, one value per diagnostics event after
//! shearing starts): the truncation d minimises Σ_{i>d} (x_i − x̄_d)² / (n − d)² over
//! d < n/2; the window starts at the later of the two truncation times and ends at the last
//! snapshot. `--from-time/--to-time` override it.
//!
//! Errors: the window's snapshots are cut into B consecutive blocks of equal time span; every
//! result is computed for each block alone, and its standard error is the standard deviation of
//! the block values over √B (blocks longer than the correlation time make this unbiased; the
//! default B = 5 keeps blocks of ≥ 5 snapshots for the presets' output cadence).

/// MSER truncation index of a series (0 for a series too short to judge).
pub fn mser(x: &[f64]) -> usize {
    let n = x.len();
    if n < 4 {
        return 0;
    }
    let (mut best, mut best_d) = (f64::INFINITY, 0);
    // Suffix sums from the end.
    let (mut s1, mut s2) = (0.0, 0.0);
    let mut stats = vec![(0.0, 0.0); n + 1];
    for i in (0..n).rev() {
        s1 += x[i];
        s2 += x[i] * x[i];
        stats[i] = (s1, s2);
    }
    for (d, &(s1, s2)) in stats.iter().enumerate().take(n / 2) {
        let m = (n - d) as f64;
        let var_sum = (s2 - s1 * s1 / m).max(0.0);
        let v = var_sum / (m * m);
        if v < best {
            best = v;
            best_d = d;
        }
    }
    best_d
}

/// Block index of a snapshot at time `t` in the window [t0, t1] cut into `blocks` equal spans.
pub fn block_of(t: f64, t0: f64, t1: f64, blocks: usize) -> usize {
    if t1 <= t0 {
        return 0;
    }
    let b = ((t - t0) / (t1 - t0) * blocks as f64).floor();
    (b.max(0.0) as usize).min(blocks - 1)
}

/// Standard error of the mean from block values (NaN ones skipped); NaN below two blocks.
pub fn block_se(values: &[f64]) -> f64 {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    let n = v.len();
    if n < 2 {
        return f64::NAN;
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    (var / n as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mser_cuts_an_initial_transient() {
        // 30 points relaxing exponentially, then 70 points of small deterministic noise.
        let x: Vec<f64> =
            (0..100)
                .map(|i| {
                    if i < 30 {
                        10.0 * (-(i as f64) / 6.0).exp() + 1.0
                    } else {
                        1.0 + 0.01 * ((i * 7 % 5) as f64 - 2.0)
                    }
                })
                .collect();
        let d = mser(&x);
        assert!((15..=32).contains(&d), "truncation at {d}");
        let flat: Vec<f64> = (0..50).map(|i| ((i * 13 % 7) as f64) * 0.1).collect();
        assert!(mser(&flat) < 10, "{}", mser(&flat));
    }

    #[test]
    fn block_se_of_known_values() {
        let se = block_se(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert!((se - (2.5f64 / 5.0).sqrt()).abs() < 1e-12);
        assert!(block_se(&[1.0]).is_nan());
        assert_eq!(block_of(0.0, 0.0, 1.0, 5), 0);
        assert_eq!(block_of(1.0, 0.0, 1.0, 5), 4);
        assert_eq!(block_of(0.45, 0.0, 1.0, 5), 2);
    }
}
