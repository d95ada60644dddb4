//! The quintic Hermite basis in normalised time and the first-order sensitivities of the
//! velocity, acceleration and jerk of one piece to its duration and boundary states.
//!
//! One piece of one joint, `0 <= s = t / h <= 1`:
//! `q(s) = p0 + d Bd(s) + h v0 Bv0(s) + h v1 Bv1(s) + h² a0 Ba0(s) + h² a1 Ba1(s)`
//! with `d = p1 - p0` (the coefficients are those of [`crate::Quintic::new`]). The `n`-th
//! time derivative is `h⁻ⁿ dⁿq/dsⁿ`, so a group with power `p` of `h` in `q` (`d`: 0,
//! velocities: 1, accelerations: 2) enters it with the factor `h^(p - n)`.

use crate::roots;

/// Coefficients (degree 0..5, lowest first) of the five basis polynomials, in the order
/// `d, v0, v1, a0, a1`.
const BASIS: [[f64; 6]; 5] = [
    [0.0, 0.0, 0.0, 10.0, -15.0, 6.0],
    [0.0, 1.0, 0.0, -6.0, 8.0, -3.0],
    [0.0, 0.0, 0.0, -4.0, 7.0, -3.0],
    [0.0, 0.0, 0.5, -1.5, 1.5, -0.5],
    [0.0, 0.0, 0.0, 0.5, -1.0, 0.5],
];

/// Power of `h` with which each group enters `q` (`d`, `v0`, `v1`, `a0`, `a1`).
const H_POWER: [i32; 5] = [0, 1, 1, 2, 2];

/// Which derivative a limit is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Order {
    /// Position (the change `q(s) - p0` from the piece's start; a position row adds the
    /// start's own offset).
    Position = 0,
    /// Velocity (first derivative).
    Velocity = 1,
    /// Acceleration (second derivative).
    Acceleration = 2,
    /// Jerk (third derivative).
    Jerk = 3,
}

/// Coefficients (lowest degree first, up to degree 5) of the `n`-th `s`-derivative of a
/// degree-5 polynomial.
fn derivative(c: &[f64; 6], n: usize) -> [f64; 6] {
    let mut out = *c;
    for _ in 0..n {
        let mut next = [0.0; 6];
        for k in 1..6 {
            next[k - 1] = out[k] * k as f64;
        }
        out = next;
    }
    out
}

fn horner(c: &[f64; 6], s: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &ck| acc * s + ck)
}

/// One joint's piece: displacement, duration and the boundary velocities and accelerations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Piece {
    /// `p1 - p0` (rad).
    pub d: f64,
    /// Duration (s).
    pub h: f64,
    /// Start velocity (rad/s).
    pub v0: f64,
    /// End velocity (rad/s).
    pub v1: f64,
    /// Start acceleration (rad/s²).
    pub a0: f64,
    /// End acceleration (rad/s²).
    pub a1: f64,
}

/// Number of variables one piece of one joint depends on: `h, v0, v1, a0, a1, p0, p1`.
pub(crate) const PIECE_VARIABLES: usize = 7;

/// A derivative value and its partial derivatives with respect to
/// `h, v0, v1, a0, a1, p0, p1` (the positions enter through `d = p1 - p0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Sensitivity {
    /// The value (rad/sⁿ).
    pub value: f64,
    /// `∂/∂h, ∂/∂v0, ∂/∂v1, ∂/∂a0, ∂/∂a1, ∂/∂p0, ∂/∂p1`.
    pub grad: [f64; PIECE_VARIABLES],
}

impl Piece {
    fn groups(&self) -> [f64; 5] {
        [self.d, self.v0, self.v1, self.a0, self.a1]
    }

    /// The `order`-th time derivative at phase `s` and its sensitivities.
    pub(crate) fn sensitivity(&self, order: Order, s: f64) -> Sensitivity {
        self.sensitivity_n(order as usize, s)
    }

    /// The position change `q(s) - p0` at phase `s` and its sensitivities (including the
    /// `p0` term: `∂q/∂p0 = 1 - Bd(s)`).
    pub(crate) fn position_sensitivity(&self, s: f64) -> Sensitivity {
        let mut out = self.sensitivity_n(0, s);
        out.grad[5] += 1.0;
        out
    }

    fn sensitivity_n(&self, n: usize, s: f64) -> Sensitivity {
        let c = self.groups();
        let mut value = 0.0;
        let mut grad = [0.0; PIECE_VARIABLES];
        for g in 0..5 {
            let basis = horner(&derivative(&BASIS[g], n), s);
            let p = H_POWER[g] - n as i32;
            let factor = self.h.powi(p);
            value += c[g] * factor * basis;
            grad[0] += c[g] * f64::from(p) * self.h.powi(p - 1) * basis;
            if g > 0 {
                grad[g] = factor * basis;
            } else {
                grad[5] = -factor * basis;
                grad[6] = factor * basis;
            }
        }
        Sensitivity { value, grad }
    }

    /// Coefficients in `s` (lowest first) of the `n`-th time derivative, `n` in 1..=4.
    fn time_derivative_poly(&self, n: usize) -> [f64; 6] {
        self.model_poly(n, &[0.0; PIECE_VARIABLES])
    }

    /// Coefficients in `s` (lowest first) of the `n`-th time derivative linearised at
    /// `self` and evaluated at the change `delta = [Δh, Δv0, Δv1, Δa0, Δa1]`:
    /// `Σ_g (h^(p-n) (c_g + Δc_g) + c_g (p - n) h^(p-n-1) Δh) B_g⁽ⁿ⁾(s)`. A zero change gives
    /// the derivative itself.
    pub(crate) fn model_poly(&self, n: usize, delta: &[f64; PIECE_VARIABLES]) -> [f64; 6] {
        let c = self.groups();
        let mut out = [0.0; 6];
        for g in 0..5 {
            let p = H_POWER[g] - n as i32;
            let dc = if g == 0 {
                delta[6] - delta[5]
            } else {
                delta[g]
            };
            let factor =
                self.h.powi(p) * (c[g] + dc) + c[g] * f64::from(p) * self.h.powi(p - 1) * delta[0];
            for (o, b) in out.iter_mut().zip(derivative(&BASIS[g], n)) {
                *o += factor * b;
            }
        }
        out
    }

    /// Phases strictly inside (0, 1) where the `order` derivative has an interior
    /// extremum (roots of the next derivative): at most four.
    pub(crate) fn critical_phases(&self, order: Order) -> ([f64; 4], usize) {
        interior_extrema(&self.time_derivative_poly(order as usize + 1), order)
    }
}

/// Roots strictly inside (0, 1) of `next` (the derivative of a polynomial of the degree of
/// the `order` derivative of a quintic: quartic, cubic, quadratic or linear).
fn interior_extrema(next: &[f64; 6], order: Order) -> ([f64; 4], usize) {
    let mut out = [0.0; 4];
    let mut count = 0;
    let mut push = |s: f64| {
        if s > 0.0 && s < 1.0 && count < 4 {
            out[count] = s;
            count += 1;
        }
    };
    match order {
        Order::Position => {
            for s in roots::quartic_in(next[4], next[3], next[2], next[1], next[0], 0.0, 1.0).iter()
            {
                push(s);
            }
        }
        Order::Velocity => {
            for s in roots::cubic_in(next[3], next[2], next[1], next[0], 0.0, 1.0).iter() {
                push(s);
            }
        }
        Order::Acceleration => {
            for s in roots::quadratic(next[2], next[1], next[0]).iter() {
                push(s);
            }
        }
        Order::Jerk => {
            for s in roots::linear(next[1], next[0]).iter() {
                push(s);
            }
        }
    }
    (out, count)
}

/// The largest `|M(s)|` over `[0, 1]` of a polynomial `M` of the degree of the `order`
/// derivative of a quintic, with its phase (ends and interior extrema).
pub(crate) fn abs_max(m: &[f64; 6], order: Order) -> (f64, f64) {
    let mut next = [0.0; 6];
    for k in 1..6 {
        next[k - 1] = m[k] * k as f64;
    }
    let (inner, count) = interior_extrema(&next, order);
    let mut best = (0.0, horner(m, 0.0).abs());
    for &s in inner[..count].iter().chain(&[1.0]) {
        let v = horner(m, s).abs();
        if v > best.1 {
            best = (s, v);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Quintic, State};
    use test_support::assert_close;

    const PIECE: Piece = Piece {
        d: 0.7,
        h: 1.3,
        v0: 0.4,
        v1: -0.2,
        a0: 0.9,
        a1: -1.1,
    };

    /// Relative step of the central differences that re-check the analytic partials.
    const FD_STEP: f64 = 1e-6;

    #[test]
    fn values_match_the_quintic_type() {
        let q = Quintic::new(
            State::new(0.1, PIECE.v0, PIECE.a0),
            State::new(0.8, PIECE.v1, PIECE.a1),
            PIECE.h,
        )
        .unwrap();
        for k in 0..=10 {
            let s = f64::from(k) / 10.0;
            let t = s * PIECE.h;
            let tol = 1e-12;
            assert_close!(
                PIECE.sensitivity(Order::Velocity, s).value,
                q.velocity(t),
                tol
            );
            assert_close!(
                PIECE.sensitivity(Order::Acceleration, s).value,
                q.acceleration(t),
                tol
            );
            assert_close!(PIECE.sensitivity(Order::Jerk, s).value, q.jerk(t), tol);
        }
    }

    #[test]
    fn partials_match_central_differences() {
        for order in [Order::Velocity, Order::Acceleration, Order::Jerk] {
            for s in [0.0, 0.27, 0.5, 0.81, 1.0] {
                let g = PIECE.sensitivity(order, s).grad;
                for (i, &analytic) in g.iter().enumerate() {
                    let bump = |e: f64| {
                        let mut p = PIECE;
                        match i {
                            0 => p.h += e,
                            1 => p.v0 += e,
                            2 => p.v1 += e,
                            3 => p.a0 += e,
                            4 => p.a1 += e,
                            5 => p.d -= e,
                            _ => p.d += e,
                        }
                        p.sensitivity(order, s).value
                    };
                    let fd = (bump(FD_STEP) - bump(-FD_STEP)) / (2.0 * FD_STEP);
                    assert_close!(analytic, fd, 1e-6 * (1.0 + fd.abs()));
                }
            }
        }
    }

    #[test]
    fn critical_phases_are_extrema() {
        let q = Quintic::new(
            State::new(0.1, PIECE.v0, PIECE.a0),
            State::new(0.8, PIECE.v1, PIECE.a1),
            PIECE.h,
        )
        .unwrap();
        let (s, n) = PIECE.critical_phases(Order::Velocity);
        for &si in &s[..n] {
            assert_close!(q.acceleration(si * PIECE.h), 0.0, 1e-10);
        }
        let (s, n) = PIECE.critical_phases(Order::Acceleration);
        for &si in &s[..n] {
            assert_close!(q.jerk(si * PIECE.h), 0.0, 1e-10);
        }
    }

    #[test]
    fn model_poly_is_the_linearisation_and_abs_max_its_peak() {
        let delta = [0.05, -0.1, 0.2, 0.3, -0.15, 0.02, -0.04];
        for order in [Order::Velocity, Order::Acceleration, Order::Jerk] {
            let m = PIECE.model_poly(order as usize, &delta);
            let mut sampled = 0.0_f64;
            for k in 0..=1000 {
                let s = f64::from(k) / 1000.0;
                let lin = PIECE.sensitivity(order, s);
                let expected =
                    lin.value + lin.grad.iter().zip(delta).map(|(g, d)| g * d).sum::<f64>();
                assert_close!(horner(&m, s), expected, 1e-12 * (1.0 + expected.abs()));
                sampled = sampled.max(expected.abs());
            }
            let (_, peak) = abs_max(&m, order);
            // The exact peak is at least every sample and not above the densest one by
            // more than the sampling can miss.
            assert!(peak >= sampled * (1.0 - 1e-12));
            assert!(peak <= sampled * (1.0 + 1e-4));
        }
    }
}
