//! Pixel rectangles ([`Roi`]) and rendered rows ([`Row`]): the types the renderer hands to the
//! sensor model. A row is sparse: a background radiance for the whole row plus explicit values on
//! a few column spans (near beams, on hulls). Its own module so that `render` and `sensor` both
//! depend on it and not on each other.

use shoal_math::Camera;

/// A pixel rectangle `[x0, x0 + width) × [y0, y0 + height)` of the camera image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Roi {
    pub x0: u32,
    pub y0: u32,
    pub width: u32,
    pub height: u32,
}

impl Roi {
    /// The whole image of a camera.
    #[must_use]
    pub fn full(camera: &Camera) -> Self {
        Self {
            x0: 0,
            y0: 0,
            width: camera.width(),
            height: camera.height(),
        }
    }

    /// This rectangle clipped to the camera image.
    #[must_use]
    pub fn clipped(&self, camera: &Camera) -> Self {
        let x0 = self.x0.min(camera.width());
        let y0 = self.y0.min(camera.height());
        Self {
            x0,
            y0,
            width: self.width.min(camera.width() - x0),
            height: self.height.min(camera.height() - y0),
        }
    }
}

/// One rendered row: background radiance and explicit spans.
#[derive(Debug, Clone, Default)]
pub struct Row {
    /// Background channel radiance of this row (veiling light).
    pub background: [f64; 3],
    /// Disjoint, sorted inclusive absolute column spans whose values are explicit.
    pub spans: Vec<(u32, u32)>,
    /// Values of the span pixels, concatenated in span order.
    pub values: Vec<[f64; 3]>,
}
