//! `[monte_carlo]`: what `shoal batch` varies from run to run (initial offsets, current), within
//! ranges the world file sets. Placeholder until the batch work lands: the table is accepted
//! empty and varies nothing.

use serde::Deserialize;

use crate::diag::{SchemaError, SourceFile};
use crate::world::WorldVehicle;

/// The raw `[monte_carlo]` table.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMonteCarlo {}

/// What a batch varies (nothing by default).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MonteCarlo {}

/// Validate `[monte_carlo]` against the world's vehicles.
pub fn parse(
    _src: &SourceFile,
    _raw: Option<&RawMonteCarlo>,
    _vehicles: &[WorldVehicle],
) -> Result<MonteCarlo, SchemaError> {
    Ok(MonteCarlo {})
}
