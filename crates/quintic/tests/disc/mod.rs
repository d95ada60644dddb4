//! The disc obstacle in joint space that the free-knot tests (`spline_optimal.rs`,
//! `spline_restore.rs`) optimise around, and their rigorous clearance certificate.

use quintic::{ConfigConstraint, Spline};

/// A disc of `radius` (rad) around `center` in the plane of joints 0 and 1 of a `dof`-joint
/// space; clearance is the distance to the disc (1-Lipschitz in q).
pub(crate) struct Disc {
    pub(crate) dof: usize,
    pub(crate) center: [f64; 2],
    pub(crate) radius: f64,
}

impl ConfigConstraint for Disc {
    fn dof(&self) -> usize {
        self.dof
    }

    fn clearance(&self, q: &[f64]) -> f64 {
        (q[0] - self.center[0]).hypot(q[1] - self.center[1]) - self.radius
    }
}

/// The disc of both test files: radius 0.2 rad around (0.5, 0) in a 2-joint space.
pub(crate) const DISC: Disc = Disc {
    dof: 2,
    center: [0.5, 0.0],
    radius: 0.2,
};

/// Samples per piece of the rigorous clearance certificate.
pub(crate) const CERTIFY_SAMPLES: usize = 2000;

/// Clearance margin asked of the optimiser (rad): more than the certificate's Lipschitz
/// bound between samples (`0.5 vmax sqrt 2 h / CERTIFY_SAMPLES`, below 1e-3 rad here).
pub(crate) const MARGIN: f64 = 2e-3;

/// Rigorous clearance certificate of a spline against `disc`: between samples `dt` apart
/// the configuration moves at most `|q'|max dt` (Euclidean, joints 0 and 1, each at most
/// `vmax`), and the clearance is 1-Lipschitz, so every sample must clear by half of that.
pub(crate) fn certified_clear(s: &Spline, disc: &Disc, vmax: f64) -> bool {
    s.trajectory().segments().iter().all(|seg| {
        let dt = seg.duration() / CERTIFY_SAMPLES as f64;
        let bound = 0.5 * vmax * std::f64::consts::SQRT_2 * dt;
        (0..=CERTIFY_SAMPLES).all(|k| {
            let q: Vec<f64> = seg
                .joints()
                .iter()
                .map(|p| p.position(dt * k as f64))
                .collect();
            disc.clearance(&q) >= bound
        })
    })
}
