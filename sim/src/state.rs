//! Struct-of-arrays particle state.

use glam::DVec3;

/// How a particle moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Integrated from forces and torques.
    Free,
    /// Moves with its own constant velocity (for example fixed in place); a contact partner of
    /// infinite mass.
    Prescribed,
    /// Glued to wall `k`: moves rigidly with it; a contact partner of infinite mass.
    Glued(u32),
}

/// Particles as parallel arrays, indexed by storage slot. Vectors in SI units.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles {
    /// Stable particle ids (unique; contact springs and logs use them).
    pub id: Vec<u32>,
    /// Position [m].
    pub pos: Vec<DVec3>,
    /// Velocity [m/s].
    pub vel: Vec<DVec3>,
    /// Angular velocity [rad/s].
    pub omega: Vec<DVec3>,
    /// Force of the last evaluation [N].
    pub force: Vec<DVec3>,
    /// Torque of the last evaluation [N m].
    pub torque: Vec<DVec3>,
    /// Radius [m].
    pub radius: Vec<f64>,
    /// Mass [kg].
    pub mass: Vec<f64>,
    /// 1/mass [1/kg]; 0 for particles that are not free.
    pub inv_mass: Vec<f64>,
    /// 1/(moment of inertia) [1/(kg m²)]; solid sphere I = 2/5 m a²; 0 when not free.
    pub inv_inertia: Vec<f64>,
    pub kind: Vec<Kind>,
}

/// `v` holds `stride` entries per particle slot; returns them with the entries of old slot
/// `order[s]` at slot `s`.
pub fn reorder_strided<T: Copy>(v: &[T], order: &[u32], stride: usize) -> Vec<T> {
    order.iter().flat_map(|&o| v[o as usize * stride..(o as usize + 1) * stride].iter().copied()).collect()
}

/// Mass of a solid sphere of radius `a` [m] and density `rho` [kg/m³].
pub fn sphere_mass(a: f64, rho: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * a * a * a * rho
}

/// Moment of inertia of a solid sphere about a diameter [kg m²].
pub fn sphere_inertia(mass: f64, a: f64) -> f64 {
    0.4 * mass * a * a
}

impl Particles {
    pub fn len(&self) -> usize {
        self.id.len()
    }

    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Appends a particle of density `rho`.
    #[allow(clippy::too_many_arguments)]
    pub fn push(&mut self, id: u32, pos: DVec3, vel: DVec3, omega: DVec3, radius: f64, rho: f64, kind: Kind) {
        let mass = sphere_mass(radius, rho);
        let free = kind == Kind::Free;
        self.id.push(id);
        self.pos.push(pos);
        self.vel.push(vel);
        self.omega.push(omega);
        self.force.push(DVec3::ZERO);
        self.torque.push(DVec3::ZERO);
        self.radius.push(radius);
        self.mass.push(mass);
        self.inv_mass.push(if free { 1.0 / mass } else { 0.0 });
        self.inv_inertia.push(if free { 1.0 / sphere_inertia(mass, radius) } else { 0.0 });
        self.kind.push(kind);
    }

    /// Reorders the particles so that new slot `s` holds the particle of old slot `order[s]`
    /// (`order` a permutation of the slots).
    pub fn permute(&mut self, order: &[u32]) {
        assert_eq!(order.len(), self.len(), "a permutation of every particle slot");
        fn gather<T: Copy>(v: &mut Vec<T>, order: &[u32]) {
            *v = reorder_strided(v, order, 1);
        }
        gather(&mut self.id, order);
        gather(&mut self.pos, order);
        gather(&mut self.vel, order);
        gather(&mut self.omega, order);
        gather(&mut self.force, order);
        gather(&mut self.torque, order);
        gather(&mut self.radius, order);
        gather(&mut self.mass, order);
        gather(&mut self.inv_mass, order);
        gather(&mut self.inv_inertia, order);
        gather(&mut self.kind, order);
    }

    /// A 64-bit FNV-1a digest of every position, velocity and spin bit, in id order: equal
    /// digests mean (up to hash collisions) bit-identical states, whatever the storage order.
    pub fn digest(&self) -> u64 {
        state_digest(&self.id, &self.pos, &self.vel, &self.omega)
    }

    pub fn radius_max(&self) -> f64 {
        self.radius.iter().copied().fold(0.0, f64::max)
    }

    pub fn radius_min(&self) -> f64 {
        self.radius.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Translational kinetic energy of the free particles [J].
    pub fn kinetic_translational(&self) -> f64 {
        (0..self.len())
            .filter(|&i| self.kind[i] == Kind::Free)
            .map(|i| 0.5 * self.mass[i] * self.vel[i].length_squared())
            .sum()
    }

    /// Rotational kinetic energy of the free particles [J].
    pub fn kinetic_rotational(&self) -> f64 {
        (0..self.len())
            .filter(|&i| self.kind[i] == Kind::Free)
            .map(|i| 0.5 * sphere_inertia(self.mass[i], self.radius[i]) * self.omega[i].length_squared())
            .sum()
    }

    /// Total momentum of the free particles [kg m/s].
    pub fn momentum(&self) -> DVec3 {
        (0..self.len()).filter(|&i| self.kind[i] == Kind::Free).map(|i| self.mass[i] * self.vel[i]).sum()
    }
}

/// The digest of [`Particles::digest`] over arrays in any storage order (slot k holds particle
/// `id[k]`): 64-bit FNV-1a of the bits of position, velocity and spin, particle by particle in
/// id order. `sim digest` takes it of a checkpoint, `sim bench` of its final state.
pub fn state_digest(id: &[u32], pos: &[DVec3], vel: &[DVec3], omega: &[DVec3]) -> u64 {
    let mut slots: Vec<usize> = (0..id.len()).collect();
    slots.sort_unstable_by_key(|&s| id[s]);
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for s in slots {
        for v in [pos[s], vel[s], omega[s]] {
            for x in v.to_array() {
                for byte in x.to_bits().to_le_bytes() {
                    h = (h ^ byte as u64).wrapping_mul(0x0000_0100_0000_01b3);
                }
            }
        }
    }
    h
}
