//! `shoal._shoal`: the Python extension module of shoal (pyo3), wrapped by the pure-Python
//! package `shoal` (`python/shoal/`). It is a thin layer over the same crates the CLI uses: the
//! closed loop of `shoal_sim` ([`sim::PySim`], with Python controllers plugged in through the
//! `shoal_control::Controller` trait, [`controller`]), the renderer of `shoal_optics` and the
//! VIOVG estimator of `shoal_vision` ([`frames`]). Files are read by `shoal_world`, so errors carry
//! the same located messages as the CLI's (`file:line: key: message`), raised as
//! `shoal.WorldError`, `shoal.FrameError` and `shoal.SimError`.
//!
//! Images and arrays cross the boundary as bytes and lists; the Python layer makes numpy arrays
//! of them (no numpy C API here, which keeps the build light).

use pyo3::prelude::*;

mod controller;
mod convert;
mod frames;
mod sim;

pyo3::create_exception!(
    shoal,
    ShoalError,
    pyo3::exceptions::PyException,
    "Base class of shoal's errors."
);
pyo3::create_exception!(
    shoal,
    WorldError,
    ShoalError,
    "A world or vehicle file is unusable (`file:line: key: message`)."
);
pyo3::create_exception!(
    shoal,
    FrameError,
    ShoalError,
    "A frame file is unusable (`file:line: key: message`)."
);
pyo3::create_exception!(
    shoal,
    SimError,
    ShoalError,
    "The simulation could not be built or stepped, or a controller's answer does not fit its vehicle."
);

#[pymodule]
fn _shoal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ShoalError", py.get_type::<ShoalError>())?;
    m.add("WorldError", py.get_type::<WorldError>())?;
    m.add("FrameError", py.get_type::<FrameError>())?;
    m.add("SimError", py.get_type::<SimError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<sim::PySim>()?;
    m.add_function(wrap_pyfunction!(frames::render, m)?)?;
    m.add_function(wrap_pyfunction!(frames::estimate, m)?)?;
    Ok(())
}
