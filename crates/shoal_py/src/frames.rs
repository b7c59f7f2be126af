//! Single frames without the loop, as `shoal render` and `shoal estimate` do them: render the
//! view a frame file describes, and estimate the pattern's pose in an image (design.md,
//! "Contract: the frame file and two commands"; the same code paths as the CLI's).

use std::path::{Path, PathBuf};
use std::time::Instant;

use pyo3::prelude::*;
use pyo3::types::PyBytes;
use shoal_optics::SensorParams;
use shoal_vision::Mode;
use shoal_vision::precise::PreciseParams;
use shoal_world::frame::{Frame, load_frame};

use crate::FrameError;
use crate::convert;

fn frame_error(e: &impl std::fmt::Display) -> PyErr {
    FrameError::new_err(e.to_string())
}

fn load(path: &Path) -> PyResult<Frame> {
    load_frame(path).map_err(|e| frame_error(&e))
}

/// Render the frame file's view: `(rgb bytes, height, width)`, row-major H×W×3.
///
/// `seed` replaces the `[sensor]` table's noise seed (`None`: the file's, default 1); `noise =
/// false` renders the expected image without shot and read noise (`shoal render --no-noise`).
#[pyfunction]
#[pyo3(signature = (frame_path, seed = Some(0), noise = true))]
#[allow(clippy::needless_pass_by_value)] // pyo3 hands arguments over by value
pub fn render(
    py: Python<'_>,
    frame_path: PathBuf,
    seed: Option<u64>,
    noise: bool,
) -> PyResult<(Py<PyBytes>, u32, u32)> {
    let frame = load(&frame_path)?;
    let scene = frame.scene(&frame_path).map_err(|e| frame_error(&e))?;
    let (mut sensor, file_seed) = frame
        .sensor
        .map_or((SensorParams::default(), 1), |s| (s.params, s.seed));
    if !noise {
        sensor.noise = false;
    }
    let seed = seed.unwrap_or(file_seed);
    let image = py.detach(|| shoal_optics::render(&scene, &frame.camera, &sensor, seed));
    let (w, h) = image.dimensions();
    Ok((PyBytes::new(py, image.as_raw()).unbind(), h, w))
}

/// Estimate the pose of the frame file's pattern in an 8-bit image given as bytes (row-major,
/// `channels` 1 or 3). Returns a dict like one line of `shoal estimate` (with the same
/// tolerances, `max_rotation_sigma_deg` and `max_translation_sigma_pct`, in the default mode).
#[pyfunction]
#[pyo3(signature = (data, height, width, channels, frame_path, mode = "default", max_rotation_sigma_deg = 3.0, max_translation_sigma_pct = 1.0))]
#[allow(clippy::too_many_arguments)]
#[allow(clippy::needless_pass_by_value)] // pyo3 hands arguments over by value
pub fn estimate<'py>(
    py: Python<'py>,
    data: &[u8],
    height: u32,
    width: u32,
    channels: u32,
    frame_path: PathBuf,
    mode: &str,
    max_rotation_sigma_deg: f64,
    max_translation_sigma_pct: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let paper = match mode {
        "default" => false,
        "paper" => true,
        other => {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "mode `{other}`: give \"default\" or \"paper\""
            )));
        }
    };
    for (name, v) in [
        ("max_rotation_sigma_deg", max_rotation_sigma_deg),
        ("max_translation_sigma_pct", max_translation_sigma_pct),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "{name} = {v}: give a positive, finite number"
            )));
        }
    }
    let params = PreciseParams {
        max_rotation_sigma: max_rotation_sigma_deg.to_radians(),
        max_translation_sigma: max_translation_sigma_pct / 100.0,
        position_only: true,
        ..PreciseParams::default()
    };
    let frame = load(&frame_path)?;
    let target = shoal_sim::output::frame_target(&frame);
    let n = height as usize * width as usize;
    if channels != 1 && channels != 3 || data.len() != n * channels as usize {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "image: {} bytes for {height}×{width}×{channels}; give an H×W×3 or H×W uint8 array",
            data.len()
        )));
    }
    let rgb = if channels == 3 {
        data.to_vec()
    } else {
        data.iter().flat_map(|&g| [g, g, g]).collect()
    };
    let Some(img) = image::RgbImage::from_raw(width, height, rgb) else {
        return Err(pyo3::exceptions::PyValueError::new_err(
            "image: the buffer does not match its size",
        ));
    };
    let (result, elapsed_ms) = py.detach(|| {
        let start = Instant::now();
        let r = if paper {
            shoal_vision::estimate(&img, &target, Mode::Paper)
        } else {
            shoal_vision::precise::estimate_with(&img, &target, &params)
        };
        (r, start.elapsed().as_secs_f64() * 1e3)
    });
    let v = shoal_sim::output::estimate_line("<array>", &result, elapsed_ms);
    convert::to_py(py, &v)
}
