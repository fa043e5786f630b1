//! The steady-state window and the statistical errors.
//!
//! Window: the start of shearing (the `RotationStarted` event) plus the initial transient,
//! found by the MSER rule (White 1997, "marginal standard error rule") applied to each of the
//! run's diagnostics series chosen (one value per diagnostics event after shearing starts): the
//! truncation d minimises Σ_{i>d} (x_i − x̄_d)² / (n − d)² over d < n/2, and the window starts at
//! the latest of the series' truncation times and ends at the last snapshot. The series
//! ([`TransientSeries`]): the kinetic energy and the contact count, which settle once the flow
//! has started, and the elastic energy of the contacts and the power the walls and the glued
//! particles put in (the drive's torque times its rate), which follow the stresses: in the
//! paper cell at μ_p = 1 they relax for 8–9 s of shearing after the first two have settled at
//! 2 s. `--from-time/--to-time` override it.
//!
//! Errors: the window's snapshots are cut into B consecutive blocks of equal time span; every
//! result is computed for each block alone, and its standard error is the standard deviation of
//! the block values over √B (blocks longer than the correlation time make this unbiased; the
//! default B = 5 keeps blocks of ≥ 5 snapshots for the presets' output cadence).

/// One diagnostics event after shearing started.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiagnosticSample {
    pub t_s: f64,
    /// Translational plus rotational kinetic energy [J].
    pub kinetic_j: f64,
    pub contacts: f64,
    /// Elastic energy of the normal and tangential springs [J].
    pub elastic_j: f64,
    /// Work of the walls and of the glued and fixed particles since the audit started [J]
    /// (cumulative).
    pub work_walls_j: f64,
}

/// A diagnostics series whose initial transient the steady window leaves out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TransientSeries {
    /// Kinetic energy.
    Kinetic,
    /// Contact count.
    Contacts,
    /// Elastic energy of the contacts (the stresses' scale).
    Elastic,
    /// Power of the walls and glued particles [W]: the work's increase between two diagnostics
    /// events over their time apart (the drive's torque times its angular rate).
    WallPower,
}

impl TransientSeries {
    /// The default: all of them.
    pub const ALL: [TransientSeries; 4] = [Self::Kinetic, Self::Contacts, Self::Elastic, Self::WallPower];

    pub fn name(self) -> &'static str {
        match self {
            Self::Kinetic => "kinetic energy",
            Self::Contacts => "contact count",
            Self::Elastic => "elastic energy",
            Self::WallPower => "wall power",
        }
    }

    /// The series' values, one per sample (the wall power one per interval between samples,
    /// at the index of the interval's first sample).
    fn values(self, samples: &[DiagnosticSample]) -> Vec<f64> {
        match self {
            Self::Kinetic => samples.iter().map(|d| d.kinetic_j).collect(),
            Self::Contacts => samples.iter().map(|d| d.contacts).collect(),
            Self::Elastic => samples.iter().map(|d| d.elastic_j).collect(),
            Self::WallPower => {
                samples.windows(2).map(|w| (w[1].work_walls_j - w[0].work_walls_j) / (w[1].t_s - w[0].t_s)).collect()
            }
        }
    }
}

/// The end of the initial transient: the latest MSER truncation index over `series`, and the
/// series that set it (the first of those that did, in the order given). `None` without series.
pub fn transient_end(samples: &[DiagnosticSample], series: &[TransientSeries]) -> Option<(usize, TransientSeries)> {
    let mut latest: Option<(usize, TransientSeries)> = None;
    for &s in series {
        let cut = mser(&s.values(samples));
        if latest.is_none_or(|(d, _)| cut > d) {
            latest = Some((cut, s));
        }
    }
    latest
}

/// How the window's start was chosen, for the tables: the series and the one that set the cut.
pub fn describe_transient(series: &[TransientSeries], set_by: TransientSeries) -> String {
    let names: Vec<&str> = series.iter().map(|s| s.name()).collect();
    let list = match names.as_slice() {
        [] => String::new(),
        [one] => one.to_string(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    };
    format!("MSER on {list} after shear start; the latest cut: {}", set_by.name())
}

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

    /// Samples every 0.1 s: kinetic energy and contacts settle within 1 s, the elastic energy
    /// and the wall power relax for 4 s (the paper cell at μ_p = 1, shortened).
    fn stress_relaxing_after_the_flow() -> Vec<DiagnosticSample> {
        let mut work = 0.0;
        (0..200)
            .map(|i| {
                let t = 0.1 * i as f64;
                let wiggle = 0.01 * ((i * 7 % 5) as f64 - 2.0);
                let power = 3.0 + 1.5 * (-t / 1.5).exp() + 0.05 * wiggle;
                let d = DiagnosticSample {
                    t_s: t,
                    kinetic_j: 1.0 + 5.0 * (-t / 0.2).exp() + wiggle,
                    contacts: 1000.0 - 100.0 * (-t / 0.2).exp() + 10.0 * wiggle,
                    elastic_j: 2.0 + 1.2 * (-t / 1.5).exp() + 0.02 * wiggle,
                    work_walls_j: work,
                };
                work += 0.1 * power;
                d
            })
            .collect()
    }

    #[test]
    fn the_steady_window_waits_for_the_stresses_to_relax() {
        let d = stress_relaxing_after_the_flow();
        let (flow_cut, _) = transient_end(&d, &[TransientSeries::Kinetic, TransientSeries::Contacts]).unwrap();
        assert!(d[flow_cut].t_s < 1.5, "kinetic energy and contacts settle early: {}", d[flow_cut].t_s);
        let (cut, by) = transient_end(&d, &TransientSeries::ALL).unwrap();
        assert!(d[cut].t_s > 3.0 && d[cut].t_s < 10.0, "cut at {} s by {by:?}", d[cut].t_s);
        assert!(matches!(by, TransientSeries::Elastic | TransientSeries::WallPower), "{by:?}");
        // Each stress series alone finds the relaxation.
        for s in [TransientSeries::Elastic, TransientSeries::WallPower] {
            let (c, _) = transient_end(&d, &[s]).unwrap();
            assert!(d[c].t_s > 3.0, "{s:?} alone cut at {} s", d[c].t_s);
        }
        assert_eq!(transient_end(&d, &[]), None);
        assert_eq!(
            describe_transient(&TransientSeries::ALL, TransientSeries::Elastic),
            "MSER on kinetic energy, contact count, elastic energy and wall power after shear start; \
             the latest cut: elastic energy"
        );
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
