//! Multiple scattering in the fast renderer: the forward-scattered halo of each beam and of its
//! image, in the small-angle approximation (SAA) of radiative transfer, after Wells (1973, "Theory
//! of small angle scattering", AGARD LS-61) — the beam-spread function (BSF) of the laser beam and
//! the point-spread function (PSF) of the water between the beam and the camera.
//!
//! In the SAA a photon that scatters at angle θ (a 2-D vector across its path) and travels a
//! further distance `d` is displaced by `θ d`. Henyey–Greenstein's phase function at small angles,
//! `p ∝ ((1 − g)² + g θ²)^(−3/2)`, is exactly the 2-D Cauchy (Poisson-kernel) law of scale
//! `θ₀ = (1 − g)/√g`, whose characteristic function is `e^(−θ₀|k|)`; displacements therefore add
//! as Cauchy widths, and Wells' BSF and PSF transforms have closed forms:
//! - the beam, `s` metres from its outlet: `B̃(k) = e^(−c s) exp(b ∫₀^s e^(−θ₀ k t) dt)` —
//!   scatterings at uniform positions along the path, each a Cauchy of width `θ₀ t`, `t` the
//!   distance still to go;
//! - the light scattered toward the camera from range `l`: the same with `l` (a scattering `u`
//!   metres from the source displaces the apparent source by `θ u`).
//!
//! The radiance across the beam's image is the line-of-sight integral of the broadened beam,
//! convolved with the PSF: in 1-D (across the line) both are Cauchy mixtures, so the image of the
//! beam point at (s, l) is `b p(ψ) P₀ e^(−c(s+l)) / sin α` times
//! `g(δ) + Σ_{n≥1} (τⁿ/n!) E[C(δ; θ₀ Σᵢ tᵢ)]`, τ = b(s + l), `C(δ; W) = W/(π(W² + δ²))`, `tᵢ`
//! uniform on the two legs (weights s and l), `δ` the distance of the line of sight from the beam
//! axis. Order 1 is integrated in closed form (a logarithm), or near an outlet, where each width
//! sees a different share of the line, by 8-point Gauss–Legendre in ln W; orders ≥ 2 use the
//! width's mean and spread (two-point quadrature). Widths below twice the core's blur `σ_e` (pixel, defocus, beam
//! waist) are added to the sharp core instead. Near the outlet the line is semi-infinite: a
//! component of width W seen `x₀` before the outlet (along the line) keeps the fraction
//! `½(1 − x₀/√(W² + δ² + x₀²))`, which is the glow around the outlet.
//!
//! The halo is evaluated in a band around each beam ([`halo_band_px`]: a few characteristic
//! widths, capped at `max_halo_px`) and fades to zero over the band's outer quarter.
//!
//! Assumptions (the SAA's): the scattered light keeps the phase value `p(ψ)` of the beam
//! direction; light scattered at large angles is spread far from the line (as path radiance over
//! a wide band, cut at `max_halo_px`) rather than removed; lines of sight nearly along the beam
//! (sin α < 0.1) use sin α = 0.1 for the halo.

use nalgebra::Vector3;

use super::{ClosestApproach, PreparedBeam, RenderOptions, closest_approach};
use crate::water::henyey_greenstein;

/// Gauss–Legendre nodes and weights on [−1, 1], 8 points (Abramowitz & Stegun, Table 25.4).
const GAUSS_LEGENDRE_8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// Cauchy width scale of Henyey–Greenstein at small angles, rad.
#[must_use]
pub fn hg_small_angle_width(g: f64) -> f64 {
    let g = g.clamp(0.05, 0.999);
    (1.0 - g) / g.sqrt()
}

/// The halo of one beam along one line of sight: `(core_gain, halo)`: the sharp line's radiance
/// is multiplied by `1 + core_gain` (forward scattering too narrow to resolve) and `halo` (W m⁻²
/// sr⁻¹ before the sensor's spectral weighting) is added.
pub(crate) fn halo_radiance(
    beam: &PreparedBeam,
    v: &Vector3<f64>,
    l_max: f64,
    inv_f: f64,
    blur2: f64,
    opts: &RenderOptions,
) -> (f64, f64) {
    let (o, bd) = (beam.origin, beam.dir);
    let ClosestApproach {
        cos_a,
        sin2,
        l0,
        s0,
    } = closest_approach(beam, v);
    if l0 <= opts.near_m || l0 > l_max || s0 > beam.s_end {
        return (0.0, 0.0);
    }
    let delta2 = (v * l0 - o - bd * s0).norm_squared();
    let s = s0.max(0.0);
    let l = (o + bd * s).norm();
    let sin_a = sin2.sqrt();
    // Distance before the outlet along the line, as seen across the line of sight (> 0 before).
    let x0 = -s0 * sin_a;
    let sigma = beam.sigma(s);
    let sigma_e2 = sigma * sigma + l * l * inv_f * inv_f * (1.0 / 12.0 + blur2);
    let w_min = 2.0 * sigma_e2.sqrt();
    let th = beam.theta0;
    let (tau_s, tau_l) = (beam.b * s, beam.b * l);
    let tau = tau_s + tau_l;
    let end = |w: f64| {
        if x0 <= 0.0 && x0 * x0 > 400.0 * (w * w + delta2) {
            1.0
        } else {
            0.5 * (1.0 - x0 / (w * w + delta2 + x0 * x0).sqrt())
        }
    };
    let cauchy = |w: f64| w / (std::f64::consts::PI * (w * w + delta2));
    let mut core = 0.0;
    let mut density = 0.0;
    // Order 1, each leg: widths θ₀ t, t uniform on [0, leg].
    for (mass, leg) in [(tau_s, s), (tau_l, l)] {
        let w_max = th * leg;
        if mass <= 0.0 {
            continue;
        }
        if w_max <= w_min {
            core += mass;
            continue;
        }
        core += mass * w_min / w_max;
        if x0 <= 0.0 && x0 * x0 > 400.0 * (w_max * w_max + delta2) {
            // Far along the line from the outlet: every width sees an unbounded line.
            let log = ((w_max * w_max + delta2) / (w_min * w_min + delta2)).ln();
            density += mass / (2.0 * std::f64::consts::PI * w_max) * log;
        } else {
            // Near the outlet each width sees its own share of the semi-infinite line: integrate
            // over the widths (uniform on [w_min, w_max]) in ln W by Gauss–Legendre.
            let (u0, u1) = (w_min.ln(), w_max.ln());
            let (mid, half) = (0.5 * (u0 + u1), 0.5 * (u1 - u0));
            let mut acc = 0.0;
            for (xi, wi) in GAUSS_LEGENDRE_8 {
                let w = (mid + half * xi).exp();
                acc += wi * w * cauchy(w) * end(w);
            }
            density += mass / w_max * half * acc;
        }
    }
    // Orders ≥ 2: a sum of n widths, mean n m₁, variance n v₁.
    let total = s + l;
    if total > 0.0 && tau > 0.0 {
        let m1 = th * (s * s + l * l) / (2.0 * total);
        let e2 = th * th * (s * s * s + l * l * l) / (3.0 * total);
        let v1 = (e2 - m1 * m1).max(0.0);
        let mut weight = tau; // τⁿ/n! at n = 1
        let mut sum = tau;
        for n in 2..=opts.max_scattering_orders {
            weight *= tau / f64::from(n);
            sum += weight;
            let nf = f64::from(n);
            let spread = (nf * v1).sqrt();
            for w in [nf * m1 - spread, nf * m1 + spread] {
                if w <= w_min {
                    core += 0.5 * weight;
                } else {
                    density += 0.5 * weight * cauchy(w) * end(w);
                }
            }
            if nf > tau && weight < 1e-7 * sum {
                break;
            }
        }
    }
    let atten = (-beam.c * (s + l)).exp();
    let phase = henyey_greenstein(beam.g, -cos_a);
    // Fade the halo out over the outer quarter of its band (smoothstep), so that the band's edge
    // (capped at `max_halo_px` in turbid water) leaves no step in the image.
    let band = halo_band_px(beam, s, (o + bd * s).z, inv_f, opts);
    let d_px = delta2.sqrt() / (l0 * inv_f);
    let t = ((band - d_px) / (0.25 * band)).clamp(0.0, 1.0);
    let taper = t * t * (3.0 - 2.0 * t);
    let halo = taper * beam.b * phase * beam.power_w * atten * density / sin_a.max(0.1);
    (core, halo)
}

/// Half-width of a beam's halo band at arc length `s` and depth `z`, pixels.
pub(crate) fn halo_band_px(
    beam: &PreparedBeam,
    s: f64,
    z: f64,
    inv_f: f64,
    opts: &RenderOptions,
) -> f64 {
    let s = s.clamp(0.0, beam.s_end);
    let l = (beam.origin + beam.dir * s).norm();
    let total = (s + l).max(1e-9);
    let m1 = beam.theta0 * (s * s + l * l) / (2.0 * total);
    let tau = beam.b * total;
    let w_char = m1 * tau.max(1.0);
    let px = opts.halo_band_widths * w_char / (z.max(opts.near_m) * inv_f);
    (px + 2.0).clamp(3.0, opts.max_halo_px)
}
