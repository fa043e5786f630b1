//! Continuum fields per toroidal bin from the summed snapshots of a window (`cg::BinSums`):
//! packing fraction, coordination, velocity and ω, stress (contact and kinetic parts) and
//! fabric for the whole, weak and strong networks, the strain-rate tensor in cylindrical
//! components, their eigen-systems and invariants, shear rate and inertial number.
//!
//! Conventions (written into every table by `columns`):
//! - tensors in the cylindrical basis (e_r, e_φ, e_z), stress positive in compression;
//! - p = T_v = tr/3 of the contact stress (the paper leaves out the kinetic part; it is given
//!   separately as `p_kinetic_pa`); σ_dev = sqrt(Σ(T_a − T_b)²/6) (`tensor::deviatoric`, the
//!   shear stress in simple shear) and the von Mises form √3·σ_dev;
//! - μ_macro = σ_dev/p; s_D of a sub-network = its σ_dev over the pressure of the whole network
//!   (its share of the whole's s_D), μ_macro of a sub-network = its σ_dev over its own p;
//! - strain rate D = ½(∇v + ∇vᵀ) of the time-averaged velocity field, axisymmetric:
//!   D_rr = ∂_r v_r, D_φφ = v_r/r, D_zz = ∂_z v_z, D_rz = ½(∂_z v_r + ∂_r v_z),
//!   D_rφ = ½ r ∂_r ω, D_zφ = ½ r ∂_z ω (ω = v_φ/r), by central differences between bin centres
//!   (one-sided next to an empty bin or the edge); γ̇ = sqrt(2 D':D') (= 2 sqrt(D_rφ² + D_zφ²)
//!   for a purely azimuthal flow); compressive, neutral, tensile directions are the
//!   eigenvectors of D's smallest, middle and largest eigenvalue (sign fixed by e_φ ≥ 0);
//! - inertial number I = γ̇ d / sqrt(p/ρ), d the mean particle diameter, ρ the material density.

use crate::cg::{ALL, BinSums, NETWORKS, STRONG, WEAK};
use crate::grid::Grid;
use crate::tensor::{
    Eigen, Mat3, Vec3, ZERO, deviatoric, eigen_symmetric, scaled, symmetric_part, trace, volumetric, von_mises,
};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldParams {
    /// Angular velocity of the driven part Ω [rad/s], if the scene has one (ω/Ω columns).
    pub omega_drive_rad_per_s: Option<f64>,
    /// Mean particle diameter [m] and material density [kg/m³] (inertial number).
    pub d_mean_m: f64,
    pub density_kg_per_m3: f64,
    /// A bin counts as filled when it holds at least this many particle centres per snapshot on
    /// average; empty bins give NaN fields and are skipped by the gradients.
    pub min_particles: f64,
}

/// Invariants of one network's stress and fabric.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Network {
    pub p_pa: f64,
    pub sigma_dev_pa: f64,
    pub sigma_vm_pa: f64,
    pub f_v: f64,
    pub f_dev: f64,
    /// Contact ends in the bin per snapshot.
    pub ends: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct BinFields {
    pub bin: usize,
    pub r_m: f64,
    pub z_m: f64,
    pub volume_m3: f64,
    pub filled: bool,
    pub particles: f64,
    pub packing_fraction: f64,
    pub coordination: f64,
    pub velocity_m_per_s: Vec3,
    pub omega_rad_per_s: f64,
    pub omega_over_drive: f64,
    pub stress_pa: [Mat3; 3],
    pub stress_kinetic_pa: Mat3,
    pub fabric: [Mat3; 3],
    pub net: [Network; 3],
    pub p_kinetic_pa: f64,
    pub strain_rate_per_s: Mat3,
    pub strain_eigen: Eigen,
    pub gamma_dot_per_s: f64,
    pub inertial_number: f64,
    pub mean_normal_force_n: f64,
}

impl BinFields {
    pub fn mu_macro(&self, net: usize) -> f64 {
        self.net[net].sigma_dev_pa / self.net[net].p_pa
    }

    /// s_D of a network: its σ_dev over the whole network's pressure.
    pub fn s_d(&self, net: usize) -> f64 {
        self.net[net].sigma_dev_pa / self.net[ALL].p_pa
    }

    pub fn compressive(&self) -> Vec3 {
        self.strain_eigen.vectors[0]
    }

    pub fn tensile(&self) -> Vec3 {
        self.strain_eigen.vectors[2]
    }

    pub fn neutral(&self) -> Vec3 {
        self.strain_eigen.vectors[1]
    }

    /// Named scalar columns (units in the names) in a fixed order.
    pub fn columns(&self) -> Vec<(String, f64)> {
        let mut c: Vec<(String, f64)> = Vec::with_capacity(96);
        let mut put = |name: &str, v: f64| c.push((name.to_owned(), v));
        put("r_m", self.r_m);
        put("z_m", self.z_m);
        put("volume_m3", self.volume_m3);
        put("particles", self.particles);
        put("packing_fraction", self.packing_fraction);
        put("coordination", self.coordination);
        put("v_r_m_per_s", self.velocity_m_per_s[0]);
        put("v_phi_m_per_s", self.velocity_m_per_s[1]);
        put("v_z_m_per_s", self.velocity_m_per_s[2]);
        put("omega_rad_per_s", self.omega_rad_per_s);
        put("omega_over_Omega", self.omega_over_drive);
        let comps = [("rr", 0, 0), ("pp", 1, 1), ("zz", 2, 2), ("rp", 0, 1), ("rz", 0, 2), ("pz", 1, 2)];
        for (n, name) in NETWORKS.iter().enumerate() {
            let s = if n == ALL { String::new() } else { format!("_{name}") };
            let net = &self.net[n];
            put(&format!("p{s}_pa"), net.p_pa);
            put(&format!("sigma_dev{s}_pa"), net.sigma_dev_pa);
            put(&format!("sigma_vm{s}_pa"), net.sigma_vm_pa);
            put(&format!("mu_macro{s}"), self.mu_macro(n));
            if n != ALL {
                put(&format!("s_d{s}"), self.s_d(n));
            }
            put(&format!("f_v{s}"), net.f_v);
            put(&format!("f_dev{s}"), net.f_dev);
            put(&format!("contact_ends{s}"), net.ends);
        }
        for (name, i, j) in comps {
            put(&format!("sigma_{name}_pa"), self.stress_pa[ALL][i][j]);
        }
        put("p_kinetic_pa", self.p_kinetic_pa);
        for (name, i, j) in comps {
            put(&format!("fabric_{name}"), self.fabric[ALL][i][j]);
        }
        for (name, i, j) in comps {
            put(&format!("d_{name}_per_s"), self.strain_rate_per_s[i][j]);
        }
        put("gamma_dot_per_s", self.gamma_dot_per_s);
        put("inertial_number", self.inertial_number);
        for (k, dir) in ["compressive", "neutral", "tensile"].iter().enumerate() {
            put(&format!("d_{dir}_per_s"), self.strain_eigen.values[k]);
            for (a, axis) in ["r", "phi", "z"].iter().enumerate() {
                put(&format!("e_{dir}_{axis}"), self.strain_eigen.vectors[k][a]);
            }
        }
        put("mean_normal_force_n", self.mean_normal_force_n);
        c
    }
}

fn invariants(stress: &Mat3, fabric: &Mat3, ends: f64) -> Network {
    let s = eigen_symmetric(stress).values;
    let f = eigen_symmetric(fabric).values;
    Network {
        p_pa: volumetric(s),
        sigma_dev_pa: deviatoric(s),
        sigma_vm_pa: von_mises(s),
        f_v: volumetric(f),
        f_dev: deviatoric(f),
        ends,
    }
}

/// Fields of every bin from the sums of `snapshots` snapshots.
pub fn compute(grid: &Grid, sums: &[BinSums], snapshots: usize, params: &FieldParams) -> Vec<BinFields> {
    let ns = snapshots.max(1) as f64;
    let nan = f64::NAN;
    let mut out: Vec<BinFields> = sums
        .iter()
        .enumerate()
        .map(|(b, s)| {
            let (i, k) = grid.ik(b);
            let vol = grid.volume(b);
            let filled = s.samples / ns >= params.min_particles && s.mass_kg > 0.0;
            let norm = 1.0 / (vol * ns);
            let stress = s.stress.map(|m| symmetric_part(&scaled(&m, norm)));
            let fabric = s.fabric.map(|m| symmetric_part(&scaled(&m, norm)));
            let kinetic = scaled(&s.kinetic, norm);
            let net = [ALL, WEAK, STRONG].map(|n| invariants(&stress[n], &fabric[n], s.ends[n] / ns));
            let velocity = if s.mass_kg > 0.0 { s.momentum.map(|x| x / s.mass_kg) } else { [nan; 3] };
            let omega = if s.mass_kg > 0.0 { s.angular / s.mass_kg } else { nan };
            BinFields {
                bin: b,
                r_m: grid.r_center(i),
                z_m: grid.z_center(k),
                volume_m3: vol,
                filled,
                particles: s.samples / ns,
                packing_fraction: s.solid_m3 * norm,
                coordination: if s.samples > 0.0 { s.ends[ALL] / s.samples } else { nan },
                velocity_m_per_s: velocity,
                omega_rad_per_s: omega,
                omega_over_drive: params.omega_drive_rad_per_s.map_or(nan, |w| omega / w),
                stress_pa: stress,
                stress_kinetic_pa: kinetic,
                fabric,
                net,
                p_kinetic_pa: trace(&kinetic) / 3.0,
                strain_rate_per_s: ZERO,
                strain_eigen: Eigen { values: [nan; 3], vectors: [[nan; 3]; 3] },
                gamma_dot_per_s: nan,
                inertial_number: nan,
                mean_normal_force_n: if s.force_count > 0.0 { s.force_sum_n / s.force_count } else { nan },
            }
        })
        .collect();
    strain_rates(grid, &mut out, params);
    for f in out.iter_mut().filter(|f| !f.filled) {
        blank(f);
    }
    out
}

fn blank(f: &mut BinFields) {
    let nan = f64::NAN;
    f.velocity_m_per_s = [nan; 3];
    f.omega_rad_per_s = nan;
    f.omega_over_drive = nan;
    f.coordination = nan;
    f.gamma_dot_per_s = nan;
    f.inertial_number = nan;
    f.strain_rate_per_s = [[nan; 3]; 3];
    f.strain_eigen = Eigen { values: [nan; 3], vectors: [[nan; 3]; 3] };
}

/// Derivative of `value` along one grid direction at `at` from its filled neighbours `lo`, `hi`
/// (spacing `h` between centres): central, or one-sided when a neighbour is missing.
fn derivative(at: f64, lo: Option<f64>, hi: Option<f64>, h: f64) -> f64 {
    match (lo, hi) {
        (Some(a), Some(b)) => (b - a) / (2.0 * h),
        (Some(a), None) => (at - a) / h,
        (None, Some(b)) => (b - at) / h,
        (None, None) => f64::NAN,
    }
}

fn strain_rates(grid: &Grid, f: &mut [BinFields], params: &FieldParams) {
    let at = |f: &[BinFields], i: isize, k: isize, q: &dyn Fn(&BinFields) -> f64| -> Option<f64> {
        if i < 0 || k < 0 || i as usize >= grid.nr || k as usize >= grid.nz {
            return None;
        }
        let b = &f[k as usize * grid.nr + i as usize];
        b.filled.then(|| q(b))
    };
    let mut rates = Vec::with_capacity(f.len());
    for b in 0..f.len() {
        let (i, k) = grid.ik(b);
        let (i, k) = (i as isize, k as isize);
        let me = &f[b];
        if !me.filled {
            rates.push(None);
            continue;
        }
        let d_r = |q: &dyn Fn(&BinFields) -> f64| derivative(q(me), at(f, i - 1, k, q), at(f, i + 1, k, q), grid.dr);
        let d_z = |q: &dyn Fn(&BinFields) -> f64| derivative(q(me), at(f, i, k - 1, q), at(f, i, k + 1, q), grid.dz);
        let vr = |x: &BinFields| x.velocity_m_per_s[0];
        let vz = |x: &BinFields| x.velocity_m_per_s[2];
        let om = |x: &BinFields| x.omega_rad_per_s;
        let r = me.r_m;
        let mut d = ZERO;
        d[0][0] = d_r(&vr);
        d[1][1] = if r > 0.0 { me.velocity_m_per_s[0] / r } else { 0.0 };
        d[2][2] = d_z(&vz);
        d[0][2] = 0.5 * (d_z(&vr) + d_r(&vz));
        d[0][1] = 0.5 * r * d_r(&om);
        d[1][2] = 0.5 * r * d_z(&om);
        d[2][0] = d[0][2];
        d[1][0] = d[0][1];
        d[2][1] = d[1][2];
        rates.push(Some(d));
    }
    for (b, d) in rates.into_iter().enumerate() {
        let Some(d) = d else { continue };
        let x = &mut f[b];
        x.strain_rate_per_s = d;
        if d.iter().flatten().any(|v| !v.is_finite()) {
            continue;
        }
        let tr = trace(&d) / 3.0;
        let mut dd = 0.0;
        for (i, row) in d.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let dev = v - if i == j { tr } else { 0.0 };
                dd += dev * dev;
            }
        }
        x.gamma_dot_per_s = (2.0 * dd).sqrt();
        let mut e = eigen_symmetric(&d);
        for v in e.vectors.iter_mut() {
            let flip = if v[1].abs() > 1e-12 { v[1] < 0.0 } else { v[0] < 0.0 };
            if flip {
                *v = v.map(|c| -c);
            }
        }
        x.strain_eigen = e;
        let p = x.net[ALL].p_pa;
        x.inertial_number = if p > 0.0 {
            x.gamma_dot_per_s * params.d_mean_m / (p / params.density_kg_per_m3).sqrt()
        } else {
            f64::NAN
        };
    }
}
