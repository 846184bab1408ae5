//! The driver's intent θ_H(t) (paper, eq. 14) and its rate.

use std::f64::consts::PI;

/// The intent profile: rest, a half-cosine rise of duration T2, a plateau of T3, a half-cosine
/// return of T2, rest. Times in s, amplitude in rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intent {
    /// T1: rest before the manoeuvre.
    pub t1: f64,
    /// T2: duration of each half-cosine.
    pub t2: f64,
    /// T3: the plateau.
    pub t3: f64,
    /// W: the amplitude.
    pub w: f64,
}

impl Default for Intent {
    /// The paper's T1 = 1 s, T2 = 5 s, T3 = 2 s, W = 1 rad.
    fn default() -> Self {
        Intent {
            t1: 1.0,
            t2: 5.0,
            t3: 2.0,
            w: 1.0,
        }
    }
}

impl Intent {
    /// θ_H(t) and θ̇_H(t).
    ///
    /// ```
    /// use cgmres_examples::haptic::intent::Intent;
    /// let i = Intent::default();
    /// assert_eq!(i.at(0.5), (0.0, 0.0));
    /// assert!((i.at(3.5).0 - 0.5).abs() < 1e-12); // half way up
    /// assert_eq!(i.at(7.0).0, 1.0);
    /// assert_eq!(i.at(20.0), (0.0, 0.0));
    /// ```
    pub fn at(&self, t: f64) -> (f64, f64) {
        let Intent { t1, t2, t3, w } = *self;
        let half = |phase: f64| {
            let a = PI * t / t2 - phase * PI / t2;
            (0.5 * w * a.cos() + 0.5 * w, -0.5 * w * a.sin() * PI / t2)
        };
        if t < t1 {
            (0.0, 0.0)
        } else if t < t1 + t2 {
            half(t1 + t2)
        } else if t < t1 + t2 + t3 {
            (w, 0.0)
        } else if t < t1 + 2.0 * t2 + t3 {
            half(t1 + t2 + t3)
        } else {
            (0.0, 0.0)
        }
    }

    /// The end of the manoeuvre, T1 + 2·T2 + T3.
    pub fn end(&self) -> f64 {
        self.t1 + 2.0 * self.t2 + self.t3
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn continuous_and_its_rate_is_the_derivative() {
        let i = Intent::default();
        for k in 1..1500 {
            let t = k as f64 * 0.01 + 0.003;
            let h = 1e-6;
            let fd = (i.at(t + h).0 - i.at(t - h).0) / (2.0 * h);
            assert!((fd - i.at(t).1).abs() < 1e-6, "t = {t}");
        }
        for edge in [1.0, 6.0, 8.0, 13.0] {
            assert!((i.at(edge - 1e-9).0 - i.at(edge + 1e-9).0).abs() < 1e-8);
        }
    }
}
