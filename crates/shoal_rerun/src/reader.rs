//! Reading a recording back (tests and tools): which entities it holds, how many timed rows each
//! has on the simulation timeline, the values of every scalar, and the size of every encoded
//! (JPEG/PNG) camera image, each fully decoded. Uses rerun's own decoder.

use std::collections::{BTreeMap, BTreeSet};

use rerun::{ChunkStore, ChunkStoreConfig, TimelineName};

use crate::recorder::{RecorderReadError, SIM_TIMELINE};

/// What a recording holds.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordingSummary {
    /// Every entity path with data (static or timed), without the leading slash.
    pub entities: BTreeSet<String>,
    /// Number of rows on the `sim_time` timeline, per entity.
    pub timed_rows: BTreeMap<String, usize>,
    /// `(t, value)` of every scalar logged under `plots/…`, keyed by the path after `plots/`.
    pub scalars: BTreeMap<String, Vec<(f64, f64)>>,
    /// `(t, width, height)` of every encoded image (`EncodedImage`), per entity, after decoding
    /// it in full.
    pub encoded_images: BTreeMap<String, Vec<(f64, u32, u32)>>,
}

/// Decode an `.rrd` stream.
pub fn read_rrd(reader: &mut dyn std::io::Read) -> Result<RecordingSummary, RecorderReadError> {
    let stores = ChunkStore::from_rrd_reader(&ChunkStoreConfig::DEFAULT, reader).map_err(|e| {
        RecorderReadError {
            message: format!("{e:#}"),
        }
    })?;
    let timeline = TimelineName::from_static_str(SIM_TIMELINE);
    let scalar_id = rerun::Scalars::descriptor_scalars().component;
    let blob_id = rerun::EncodedImage::descriptor_blob().component;
    let mut out = RecordingSummary::default();
    for (id, store) in &stores {
        if !id.is_recording() {
            continue;
        }
        for chunk in store.iter_physical_chunks() {
            let path = chunk.entity_path().to_string();
            let path = path.trim_start_matches('/').to_string();
            out.entities.insert(path.clone());
            let Some(times) = chunk.timelines().get(&timeline) else {
                continue;
            };
            *out.timed_rows.entry(path.clone()).or_default() += chunk.num_rows();
            if let Some(key) = path.strip_prefix("plots/") {
                let values = chunk.iter_component::<rerun::components::Scalar>(scalar_id);
                let series = out.scalars.entry(key.to_string()).or_default();
                for (t, batch) in times.times_raw().iter().zip(values) {
                    for v in batch.iter() {
                        series.push((*t as f64 * 1e-9, v.0.0));
                    }
                }
            }
            let blobs = chunk.iter_component::<rerun::components::Blob>(blob_id);
            let mut images = Vec::new();
            for (t, batch) in times.times_raw().iter().zip(blobs) {
                for blob in batch.iter() {
                    let bytes: &[u8] = &blob.0.0;
                    let decoded =
                        image::load_from_memory(bytes).map_err(|e| RecorderReadError {
                            message: format!("{path}: image at t = {t} ns: {e}"),
                        })?;
                    images.push((*t as f64 * 1e-9, decoded.width(), decoded.height()));
                }
            }
            if !images.is_empty() {
                out.encoded_images.entry(path).or_default().extend(images);
            }
        }
    }
    for series in out.scalars.values_mut() {
        series.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    for images in out.encoded_images.values_mut() {
        images.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    Ok(out)
}
