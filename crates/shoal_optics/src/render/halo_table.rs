//! A per-beam table of the multiple-scattering halo ([`super::halo`]), so that the halo band —
//! often hundreds of pixels wide — costs a table look-up per pixel instead of a series over the
//! orders of scattering.
//!
//! A straight beam projects to a straight line in the camera's normalised (undistorted) image
//! plane. A pixel is located by two coordinates: the arc length `s` of the beam point whose image
//! is the foot of the pixel's perpendicular on that line (the projective map from the position
//! along the image line to `s` is a Möbius transform, inverted in closed form), and its signed
//! distance `d` from the line in pixels. The table holds the exact [`super::halo::halo_radiance`]
//! at nodes `(sᵢ, dⱼ)` — the line of sight through the node's image point — and a pixel takes the
//! bilinear interpolation of its four neighbours.
//!
//! The nodes depend only on the beam and the camera, not on the region of interest: the stations
//! `sᵢ` are walked out from the outlet with steps that grow in proportion to `|s|` (logarithmic
//! spacing) and never exceed a few pixels of image length; the offsets `dⱼ` are spaced as
//! `(1 + u)² − 1` in `u` (fine near the line, where the halo has its cusp, coarse far out). A
//! region of interest evaluates only the stations its band reaches, and gets the same values as the
//! whole frame. Lines of sight that end on a hull, and beams seen nearly end-on (whose image is not
//! a line), keep the exact per-pixel evaluation.

use nalgebra::Vector3;

use super::{PreparedBeam, RenderOptions, halo};

/// Spacing controls of a [`HaloTable`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HaloTableSpacing {
    /// Station step as a fraction of `|s| + h` (h: two pixels' length at the outlet).
    pub station_growth: f64,
    /// Largest station step in image pixels along the line.
    pub station_max_px: f64,
    /// Offset scale `h_d`, pixels: `dⱼ = h_d ((1 + j κ)² − 1)`.
    pub offset_scale_px: f64,
    /// Offset step `κ` in the square-root coordinate.
    pub offset_step: f64,
}

impl Default for HaloTableSpacing {
    fn default() -> Self {
        Self {
            station_growth: 0.15,
            station_max_px: 32.0,
            offset_scale_px: 0.5,
            offset_step: 0.5,
        }
    }
}

/// Beams seen closer to end-on than this (the sine of the angle between the beam and the line of
/// sight to its reference point) keep the exact evaluation: their image is too short for the band
/// around it to be described by a distance from a line (the table's total light is then off by up
/// to a few per cent at sin 0.3 and tens of per cent at 0.1).
const MIN_SIN_VIEW: f64 = 0.3;

/// Column step of the coarse halo samples, and the distances from the line (pixels) beyond which
/// the halo is sampled every [`COARSE_STEP`]-th or every second column.
const COARSE_STEP: i32 = 4;
const COARSE_FROM_PX: f64 = 48.0;
const HALF_FROM_PX: f64 = 24.0;

/// Most stations a beam may have (beyond it, the beam keeps the exact evaluation).
const MAX_STATIONS: usize = 20_000;

/// The tabulated halo of one beam (see the module documentation).
#[derive(Debug, Clone)]
pub(crate) struct HaloTable {
    /// Reference point of the image line and its unit direction and normal (normalised units).
    q_ref: [f64; 2],
    e: [f64; 2],
    n: [f64; 2],
    /// Pixels per normalised unit.
    f: f64,
    /// The position `t` of each evaluated station's image along the line (stations ascending in
    /// s), pixels, multiplied by `t_sign` so that it ascends too.
    station_t: Vec<f64>,
    t_sign: f64,
    /// `lut[k]`: the last station whose `t` is at most `station_t[0] + k` pixels.
    lut: Vec<u32>,
    /// Offsets of one side, pixels, ascending from 0.
    offsets: Vec<f64>,
    /// `1 / h_d` and `1 / κ` of the offsets.
    inv_offset_scale: f64,
    inv_offset_step: f64,
    /// `1 / (station_t[i + 1] − station_t[i])` (0 where they coincide).
    inv_gap: Vec<f64>,
    /// `[station]` → the core gain (on the line; it depends on the station only).
    core_gain: Vec<f64>,
    /// `[station][offset index over both sides]` → the halo, stored as `f32` (a relative precision
    /// of 6 × 10⁻⁸, far below the sensor's); the offset index runs `0..2 m − 1` for
    /// `−d_{m−1} … 0 … d_{m−1}`.
    values: Vec<f32>,
}

impl HaloTable {
    /// The table of `beam` over the arc `[s_lo, s_hi]` (the part the region of interest can see),
    /// or `None` when the beam's image is not a line (seen end-on) or has no stations there.
    pub(crate) fn build(
        beam: &PreparedBeam,
        inv_f: f64,
        blur2: f64,
        opts: &RenderOptions,
        spacing: HaloTableSpacing,
        (s_lo, s_hi): (f64, f64),
    ) -> Option<Self> {
        let (o, bd) = (beam.origin, beam.dir);
        let near = opts.near_m.max(1e-3);
        // A reference arc length in front of the camera, independent of the region of interest.
        let s_ref = if o.z > near {
            0.0
        } else if bd.z > 1e-9 {
            (2.0 * near - o.z) / bd.z
        } else {
            return None;
        };
        let p_ref = o + bd * s_ref;
        let q_ref = [p_ref.x / p_ref.z, p_ref.y / p_ref.z];
        // The image line's direction: D P_z − P D_z (the same at every s).
        let dir = [bd.x * o.z - o.x * bd.z, bd.y * o.z - o.y * bd.z];
        let dn = dir[0].hypot(dir[1]);
        // End-on: the beam's image is (nearly) a point, not a line.
        let sin_view = (bd.cross(&p_ref)).norm() / p_ref.norm();
        if dn < 1e-12 || sin_view < MIN_SIN_VIEW {
            return None;
        }
        let e = [dir[0] / dn, dir[1] / dn];
        let n = [-e[1], e[0]];
        let f = 1.0 / inv_f;
        let stations = Self::stations(beam, inv_f, opts, spacing, (s_lo, s_hi))?;
        // Each station's position along the image line (pixels); it moves monotonically with s
        // on the beam's side of the camera plane, which the arc is clipped to (stations behind
        // the plane take the first position in front of it).
        let t_of = |s: f64| {
            let p = o + bd * s;
            let z = p.z.max(near);
            ((p.x / z - q_ref[0]) * e[0] + (p.y / z - q_ref[1]) * e[1]) * f
        };
        let mut station_t: Vec<f64> = stations.iter().map(|&s| t_of(s)).collect();
        let t_sign = if station_t[station_t.len() - 1] >= station_t[0] {
            1.0
        } else {
            -1.0
        };
        for t in &mut station_t {
            *t *= t_sign;
        }
        // Guard against a non-monotonic step (a station behind the camera plane).
        for k in 1..station_t.len() {
            if station_t[k] < station_t[k - 1] {
                station_t[k] = station_t[k - 1];
            }
        }
        let span = station_t[station_t.len() - 1] - station_t[0];
        if !span.is_finite() || span > 1e6 {
            return None;
        }
        let inv_gap: Vec<f64> = station_t
            .windows(2)
            .map(|w| {
                if w[1] > w[0] {
                    1.0 / (w[1] - w[0])
                } else {
                    0.0
                }
            })
            .collect();
        let lut: Vec<u32> = (0..=span.ceil() as usize)
            .map(|k| {
                let t = station_t[0] + k as f64;
                (station_t.partition_point(|&x| x <= t).max(1) - 1) as u32
            })
            .collect();
        let offsets = Self::offsets(opts.max_halo_px, spacing);
        let m = offsets.len();
        let mut values = vec![0.0_f32; stations.len() * (2 * m - 1)];
        let mut core_gain = vec![0.0; stations.len()];
        for (i, &s) in stations.iter().enumerate() {
            let p = o + bd * s;
            if p.z <= near {
                continue;
            }
            let q = [p.x / p.z, p.y / p.z];
            let band = halo::halo_band_px(beam, s, p.z, inv_f, opts);
            let row = &mut values[i * (2 * m - 1)..(i + 1) * (2 * m - 1)];
            // Each side out to the first node beyond the band (where the halo has faded to zero);
            // the core gain only matters near the line.
            for side in [1.0, -1.0] {
                for j in 0..m {
                    if side < 0.0 && j == 0 {
                        continue;
                    }
                    if j > 0 && offsets[j - 1] > band {
                        break;
                    }
                    let d = side * offsets[j];
                    let k = if side > 0.0 { m - 1 + j } else { m - 1 - j };
                    let pt = [q[0] + n[0] * d * inv_f, q[1] + n[1] * d * inv_f];
                    let v = Vector3::new(pt[0], pt[1], 1.0).normalize();
                    let (cg, h) = halo::halo_radiance(beam, &v, f64::INFINITY, inv_f, blur2, opts);
                    row[k] = h as f32;
                    if j == 0 {
                        core_gain[i] = cg;
                    }
                }
            }
        }
        Some(Self {
            q_ref,
            e,
            n,
            f,
            station_t,
            t_sign,
            lut,
            offsets,
            inv_offset_scale: 1.0 / spacing.offset_scale_px,
            inv_offset_step: 1.0 / spacing.offset_step,
            inv_gap,
            core_gain,
            values,
        })
    }

    /// The stations within `[s_lo, s_hi]` and one beyond each end, from the beam's whole station
    /// walk (which depends only on the beam and the camera).
    fn stations(
        beam: &PreparedBeam,
        inv_f: f64,
        opts: &RenderOptions,
        spacing: HaloTableSpacing,
        (s_lo, s_hi): (f64, f64),
    ) -> Option<Vec<f64>> {
        let (o, bd) = (beam.origin, beam.dir);
        let h = 2.0 * o.norm().max(0.05) * inv_f;
        let s_min = -(opts.max_halo_px * o.norm().max(0.05) * inv_f / 0.1).min(beam.s_end);
        // The step at s: logarithmic growth, capped at `station_max_px` of image length.
        let step = |s: f64| -> f64 {
            let mut ds = spacing.station_growth * (s.abs() + h);
            let p = o + bd * s;
            if p.z > opts.near_m {
                // |dq/ds| = |D P_z − P D_z| / z² in normalised units.
                let dx = bd.x * p.z - p.x * bd.z;
                let dy = bd.y * p.z - p.y * bd.z;
                let speed = dx.hypot(dy) / (p.z * p.z);
                if speed > 0.0 {
                    ds = ds.min(spacing.station_max_px * inv_f / speed);
                }
            }
            ds.max(0.05 * h)
        };
        // Walk from the outlet to `limit` in the direction `sign`, the outlet excluded (`counted`
        // stations already count toward the cap: the outlet, for the walk up the beam).
        let walk = |sign: f64, limit: f64, counted: usize| -> Option<Vec<f64>> {
            let mut out = Vec::new();
            let mut s = 0.0_f64;
            while sign * s < sign * limit {
                s = sign * (sign * (s + sign * step(s))).min(sign * limit);
                out.push(s);
                if out.len() + counted > MAX_STATIONS {
                    return None;
                }
            }
            Some(out)
        };
        let mut all = walk(-1.0, s_min, 0)?;
        all.reverse();
        all.push(0.0);
        all.extend(walk(1.0, beam.s_end, 1)?);
        let first = all.partition_point(|&x| x < s_lo).saturating_sub(1);
        let last = (all.partition_point(|&x| x <= s_hi) + 1).min(all.len());
        (last >= first + 2).then(|| all[first..last].to_vec())
    }

    /// One side's offsets from the line, pixels: `h_d ((1 + j κ)² − 1)` up to beyond `max_px`.
    fn offsets(max_px: f64, spacing: HaloTableSpacing) -> Vec<f64> {
        let mut v = Vec::new();
        let mut j = 0.0;
        loop {
            let d = spacing.offset_scale_px * ((1.0 + j * spacing.offset_step).powi(2) - 1.0);
            v.push(d);
            if d > max_px {
                return v;
            }
            j += 1.0;
        }
    }

    /// `(core_gain, halo)` at the pixel whose normalised image coordinates are `(xn, yn)`.
    pub(crate) fn lookup(&self, xn: f64, yn: f64) -> (f64, f64) {
        let mut hint = usize::MAX;
        self.lookup_hinted(xn, yn, &mut hint)
    }

    /// The halo (without the core gain) along the columns `lo..=hi` of one row (`out[i]` for
    /// column `lo + i`), `xn(col)` the normalised x of a column. Far from the line the halo is
    /// smooth on the scale of the distance, so it is looked up every [`COARSE_STEP`]-th column
    /// (or every second) and interpolated linearly between (relative error about `(h/d)²·¾` for
    /// a `1/d²` tail, 0.5 % at the thresholds). The samples sit on absolute columns, so a
    /// region of interest gets the same values as the whole frame.
    pub(crate) fn halo_along_row(
        &self,
        yn: f64,
        (lo, hi): (i32, i32),
        xn: &dyn Fn(i32) -> f64,
        out: &mut [f64],
    ) {
        let mut hint = usize::MAX;
        let d_of = |col: i32| {
            let x = xn(col);
            ((x - self.q_ref[0]) * self.n[0] + (yn - self.q_ref[1]) * self.n[1]) * self.f
        };
        // The last coarse sample, reused as the start of the next interval.
        let mut cached: Option<(i32, f64)> = None;
        let mut sample = |c: i32, hint: &mut usize| -> f64 {
            match cached {
                Some((cc, v)) if cc == c => v,
                _ => {
                    let v = self.lookup_hinted(xn(c), yn, hint).1;
                    cached = Some((c, v));
                    v
                }
            }
        };
        let mut col = lo;
        while col <= hi {
            let b0 = col.div_euclid(COARSE_STEP) * COARSE_STEP;
            let b1 = b0 + COARSE_STEP;
            let (d0, d1) = (d_of(b0), d_of(b1));
            let d_min = if d0.signum() == d1.signum() {
                d0.abs().min(d1.abs())
            } else {
                0.0
            };
            let step = if d_min >= COARSE_FROM_PX {
                COARSE_STEP
            } else if d_min >= HALF_FROM_PX {
                2
            } else {
                1
            };
            let end = hi.min(b1 - 1);
            if step == 1 {
                for c in col..=end {
                    out[(c - lo) as usize] = self.lookup_hinted(xn(c), yn, &mut hint).1;
                }
            } else {
                let mut a = b0 + (col - b0) / step * step;
                while a <= end {
                    let va = sample(a, &mut hint);
                    let vb = sample(a + step, &mut hint);
                    for c in a.max(col)..=(a + step - 1).min(end) {
                        let w = f64::from(c - a) / f64::from(step);
                        out[(c - lo) as usize] = (1.0 - w) * va + w * vb;
                    }
                    a += step;
                }
            }
            col = end + 1;
        }
    }

    /// [`Self::lookup`] starting the search for the station interval at `hint` (the previous
    /// pixel's; `usize::MAX` for none). The interval found, and so the value, do not depend on it.
    fn lookup_hinted(&self, xn: f64, yn: f64, hint: &mut usize) -> (f64, f64) {
        let (mx, my) = (xn - self.q_ref[0], yn - self.q_ref[1]);
        let t = self.t_sign * (mx * self.e[0] + my * self.e[1]) * self.f;
        let d = (mx * self.n[0] + my * self.n[1]) * self.f;
        let st = &self.station_t;
        let last = st.len() - 1;
        // Station interval, interpolated along the image line (beyond either end: the end).
        let t = t.clamp(st[0], st[last]);
        let mut i = if *hint < last {
            *hint
        } else {
            self.lut[((t - st[0]) as usize).min(self.lut.len() - 1)] as usize
        };
        while i > 0 && st[i] > t {
            i -= 1;
        }
        while i + 1 < last && st[i + 1] <= t {
            i += 1;
        }
        let i = i.min(last - 1);
        *hint = i;
        let ws = ((t - st[i]) * self.inv_gap[i]).clamp(0.0, 1.0);
        let cg = (1.0 - ws) * self.core_gain[i] + ws * self.core_gain[i + 1];
        // Offset index: invert d = h ((1 + u)² − 1), u = j κ; interpolate linearly in u.
        let m = self.offsets.len();
        let ad = d.abs();
        let u = ((1.0 + ad * self.inv_offset_scale).sqrt() - 1.0) * self.inv_offset_step;
        if u >= (m - 1) as f64 {
            return (cg, 0.0);
        }
        let j = u as usize;
        let wd = u - j as f64;
        let (k0, k1) = if d >= 0.0 {
            (m - 1 + j, m + j)
        } else {
            (m - 1 - j, m - 2 - j)
        };
        let row = 2 * m - 1;
        let at = |si: usize, k: usize| f64::from(self.values[si * row + k]);
        let (v00, v01, v10, v11) = (at(i, k0), at(i, k1), at(i + 1, k0), at(i + 1, k1));
        let halo = (1.0 - ws) * ((1.0 - wd) * v00 + wd * v01) + ws * ((1.0 - wd) * v10 + wd * v11);
        (cg, halo)
    }
}
