//! Typed parameters of a vehicle's navigation sensors and of its dead-reckoning filter, with
//! defaults from named vehicle classes ([`NavClass`]). Every default names its source.
//!
//! Sources (cited below by their tag):
//! - **[T13]** Tang, Wang, Li, Wu, "A novel INS and Doppler sensors calibration method for long
//!   range underwater vehicle navigation", *Sensors* 13(11), 14583–14600 (2013): a 0.03 °/h (1σ)
//!   ring-laser-gyro INS with 5·10⁻⁵ g (1σ) accelerometers and a DVL of 0.5 % V ± 0.5 cm/s
//!   reaches about 0.1 % (river) and 0.2 % (sea trial) of the distance travelled, CEP.
//! - **[HR10]** Hench & Rosman, "Analysis of bottom-track and compass error in a self-contained
//!   acoustic Doppler diver navigation console", *J. Atmos. Oceanic Technol.* 27(7), 1229–1238
//!   (2010): DVL + magnetic compass dead reckoning, up to 5 % of the track length before and
//!   below 1 % after an in-situ compass calibration; the error is dominated by the compass.
//! - **[TW04]** Titterton & Weston, *Strapdown Inertial Navigation Technology*, 2nd ed. (2004),
//!   ch. 10 (gyrocompass alignment): the heading error of a gyrocompassing INS is
//!   δψ ≈ δω / (Ω_E cos L), δω the gyro bias, Ω_E = 7.292·10⁻⁵ rad/s, L the latitude.
//! - **[P14]** Paull, Saeedi, Seto, Li, "AUV navigation and localization: a review", *IEEE J.
//!   Oceanic Eng.* 39(1), 131–149 (2014): the sensor classes (AHRS/INS, DVL bottom and water
//!   track, pressure depth, USBL fixes) and dead reckoning between fixes.
//! - **[RDI]** Teledyne RD Instruments, Workhorse Navigator DVL datasheet, 1200 kHz: bottom track
//!   from 0.5 m to 30 m altitude, long-term accuracy ±0.2 % ± 0.1 cm/s (the REMUS 100's DVL).
//! - **[NK]** Nortek DVL1000 (as quoted in VideoRay's Defender training material): bottom track
//!   up to about 75 m altitude; long-term accuracy ±0.1 % ± 0.1 cm/s.
//! - **[PS]** Paroscientific Digiquartz depth sensors: 0.01 % of full scale.
//! - **[XS]** Xsens MTi-100-series MEMS AHRS datasheet: gyro in-run bias stability 10 °/h, gyro
//!   noise density 0.01 °/s/√Hz, accelerometer noise density 60 µg/√Hz, magnetic heading about
//!   1°, roll/pitch about 0.2° dynamic.
//! - **[USBL]** USBL fixes: high-end systems below 0.1 % of the slant range (Drms, EvoLogics S2C
//!   USBL as quoted by its reseller); a low-cost ROV locator shows about ±2° of bearing scatter,
//!   i.e. ~3.5 % of the range (Cerulean ROV Locator accuracy test at 110 m slant range).
//!
//! Figures marked *(datasheet, as recalled)* were not re-read for this crate; they are the
//! order of magnitude the named datasheet gives and are kept as named constants so they can be
//! checked and changed in one place.

use nalgebra::Vector3;

/// Standard gravity, m/s² (to convert the datasheets' µg and g figures).
pub const STANDARD_GRAVITY_MPS2: f64 = 9.806_65;
/// Earth's rotation rate Ω_E, rad/s (WGS 84).
pub const EARTH_RATE_RAD_S: f64 = 7.292_115e-5;

/// Degrees per hour → rad/s.
#[must_use]
pub fn deg_per_hour(x: f64) -> f64 {
    x.to_radians() / 3600.0
}

/// A named class of vehicle navigation suite; it chooses every default of [`NavParams`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NavClass {
    /// A REMUS 100-class AUV with a DVL-aided ring-laser/fibre-optic INS (gyrocompass heading)
    /// and a 1200 kHz DVL: drift 0.2 % of the distance travelled, CEP [T13].
    MidGradeDvlIns,
    /// A small AUV with a magnetic MEMS AHRS and a DVL: drift about 1 % of the distance
    /// travelled [HR10], dominated by the compass.
    MagneticDvl,
    /// An ROV: magnetic MEMS AHRS, a longer-range DVL [NK] and USBL fixes from its ship.
    Rov,
    /// Every sensor exact (no noise, no bias, no latency): the sensors stage still runs, the
    /// solution equals the truth. For tests and idealised studies only.
    Exact,
}

impl NavClass {
    /// The name used in world files.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::MidGradeDvlIns => "mid_grade_dvl_ins",
            Self::MagneticDvl => "magnetic_dvl",
            Self::Rov => "rov",
            Self::Exact => "exact",
        }
    }

    /// Every class, in a fixed order (for error messages listing the choices).
    pub const ALL: [NavClass; 4] = [
        Self::MidGradeDvlIns,
        Self::MagneticDvl,
        Self::Rov,
        Self::Exact,
    ];

    /// The class of a world-file name.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }
}

/// Where the AHRS's heading comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeadingReference {
    /// North found from the Earth's rotation by the INS's gyros; error set by the gyro bias [TW04].
    Gyrocompass,
    /// A magnetometer: a calibration-residual bias of about a degree [HR10, XS].
    Magnetic,
}

impl HeadingReference {
    /// The name used in world files.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Gyrocompass => "gyrocompass",
            Self::Magnetic => "magnetic",
        }
    }

    /// The reference of a world-file name.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        [Self::Gyrocompass, Self::Magnetic]
            .into_iter()
            .find(|c| c.name() == name)
    }
}

/// Attitude and heading reference: roll, pitch and heading readings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AhrsParams {
    pub heading_reference: HeadingReference,
    /// Output rate, Hz (readings are held between samples).
    pub rate_hz: f64,
    /// White noise on roll and on pitch, rad (1σ per reading).
    pub roll_pitch_sigma_rad: f64,
    /// White noise on heading, rad (1σ per reading).
    pub heading_sigma_rad: f64,
    /// Heading bias drawn once per run, rad (1σ).
    pub heading_bias_sigma_rad: f64,
    /// Heading random walk, rad/√s: the heading error's variance grows by this squared per second.
    pub heading_random_walk_rad_per_sqrt_s: f64,
}

/// Default latitude for the gyrocompass heading error [TW04], rad (45°).
pub const DEFAULT_LATITUDE_RAD: f64 = std::f64::consts::FRAC_PI_4;

impl AhrsParams {
    /// A gyrocompassing INS whose gyros have the bias `gyro_bias_rad_s` (1σ), at `latitude_rad`:
    /// heading bias δω / (Ω_E cos L) [TW04]; 0.03 °/h at 45° gives 0.16°.
    #[must_use]
    pub fn gyrocompass(gyro_bias_rad_s: f64, latitude_rad: f64) -> Self {
        Self {
            heading_reference: HeadingReference::Gyrocompass,
            // INS attitude outputs of 25–200 Hz are usual; 25 Hz is the slowest of them.
            rate_hz: 25.0,
            // Roll/pitch of a DVL-aided RLG/FOG INS: a few hundredths of a degree (0.01–0.05°
            // in iXblue PHINS / Kearfott SeaNav class datasheets, as recalled); 0.03°.
            roll_pitch_sigma_rad: 0.03_f64.to_radians(),
            // Short-term heading jitter of such an INS, same datasheets: 0.01°.
            heading_sigma_rad: 0.01_f64.to_radians(),
            heading_bias_sigma_rad: gyro_bias_rad_s / (EARTH_RATE_RAD_S * latitude_rad.cos()),
            // The angle random walk of a 0.03 °/h RLG, 0.003 °/√h (datasheet, as recalled).
            heading_random_walk_rad_per_sqrt_s: 0.003_f64.to_radians() / 60.0,
        }
    }

    /// A magnetic MEMS AHRS [XS]: heading about 1° (a calibration residual, constant over a
    /// run, as [HR10] found), roll/pitch 0.2°.
    #[must_use]
    pub fn magnetic() -> Self {
        Self {
            heading_reference: HeadingReference::Magnetic,
            // [XS]: outputs up to 400 Hz; 50 Hz is a usual setting.
            rate_hz: 50.0,
            roll_pitch_sigma_rad: 0.2_f64.to_radians(),
            // Heading jitter of a fused magnetic heading, 0.2° (same order as roll/pitch [XS]).
            heading_sigma_rad: 0.2_f64.to_radians(),
            heading_bias_sigma_rad: 1.0_f64.to_radians(),
            // The magnetic reference bounds the error: no random walk beyond the jitter.
            heading_random_walk_rad_per_sqrt_s: 0.0,
        }
    }
}

/// Doppler velocity log: bottom track (velocity over ground) and water track (through water).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DvlParams {
    /// Ping rate, Hz (readings are held between pings).
    pub rate_hz: f64,
    /// Scale-factor error drawn once per run (a fraction, 1σ): sound speed, alignment residual.
    pub scale_factor_sigma: f64,
    /// Bias per axis drawn once per run, m/s (1σ).
    pub bias_sigma_mps: f64,
    /// White noise of the bottom track per ping and axis, m/s (1σ).
    pub bottom_sigma_mps: f64,
    /// White noise of the water track per ping and axis, m/s (1σ).
    pub water_sigma_mps: f64,
    /// Beyond this altitude above the seabed the bottom track is lost, m.
    pub max_altitude_m: f64,
    /// Below this altitude (inside the blanking distance) the bottom track is lost, m.
    pub min_altitude_m: f64,
}

impl DvlParams {
    /// A 1200 kHz Workhorse Navigator [RDI], as on the REMUS 100.
    #[must_use]
    pub fn rdi_1200khz() -> Self {
        Self {
            // Up to ~7 Hz per [RDI] (as recalled); 5 Hz.
            rate_hz: 5.0,
            // Long-term accuracy ±0.2 % [RDI] taken as a 2σ bound.
            scale_factor_sigma: 0.001,
            // The "± 0.1 cm/s" term of [RDI].
            bias_sigma_mps: 0.001,
            // Single-ping precision of a few mm/s at AUV speeds (datasheet, as recalled).
            bottom_sigma_mps: 0.003,
            // Water track is noisier than bottom track: ~1 cm/s per ping (as recalled).
            water_sigma_mps: 0.01,
            max_altitude_m: 30.0,
            min_altitude_m: 0.5,
        }
    }

    /// A 1 MHz Nortek DVL1000 [NK].
    #[must_use]
    pub fn nortek_dvl1000() -> Self {
        Self {
            rate_hz: 8.0,
            // ±0.1 % [NK] as a 2σ bound.
            scale_factor_sigma: 0.0005,
            bias_sigma_mps: 0.001,
            bottom_sigma_mps: 0.003,
            water_sigma_mps: 0.01,
            max_altitude_m: 75.0,
            // Minimum altitude 0.1 m (datasheet, as recalled).
            min_altitude_m: 0.1,
        }
    }
}

/// Pressure depth sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthParams {
    pub rate_hz: f64,
    /// White noise, m (1σ).
    pub sigma_m: f64,
    /// Constant offset, m (a wrong surface pressure or water density).
    pub bias_m: f64,
}

impl DepthParams {
    /// 0.01 % of a 100 m full scale [PS]: 1 cm.
    #[must_use]
    pub fn digiquartz_100m() -> Self {
        Self {
            rate_hz: 10.0,
            sigma_m: 1e-4 * 100.0,
            bias_m: 0.0,
        }
    }
}

/// Rate gyros (the angular rates the controllers receive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroParams {
    pub rate_hz: f64,
    /// Bias per axis drawn once per run, rad/s (1σ).
    pub bias_sigma_rad_s: f64,
    /// White-noise density (angle random walk), rad/s/√Hz: σ per reading = density · √rate.
    pub noise_density_rad_s_per_sqrt_hz: f64,
}

impl GyroParams {
    /// The RLG of [T13]: 0.03 °/h bias; angle random walk 0.003 °/√h (as recalled).
    #[must_use]
    pub fn rlg() -> Self {
        Self {
            rate_hz: 100.0,
            bias_sigma_rad_s: deg_per_hour(0.03),
            // 0.003 °/√h = 0.003/60 °/√s.
            noise_density_rad_s_per_sqrt_hz: 0.003_f64.to_radians() / 60.0,
        }
    }

    /// A MEMS gyro [XS]: 10 °/h bias stability, 0.01 °/s/√Hz.
    #[must_use]
    pub fn mems() -> Self {
        Self {
            rate_hz: 100.0,
            bias_sigma_rad_s: deg_per_hour(10.0),
            noise_density_rad_s_per_sqrt_hz: 0.01_f64.to_radians(),
        }
    }
}

/// Accelerometers and the contact detector built on them: a contact is sensed when the
/// gravity-compensated acceleration exceeds a threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuParams {
    pub rate_hz: f64,
    /// Bias per axis drawn once per run, m/s² (1σ).
    pub bias_sigma_mps2: f64,
    /// White-noise density, m/s²/√Hz: σ per reading = density · √rate.
    pub noise_density_mps2_per_sqrt_hz: f64,
    /// A contact is sensed when |a| exceeds this, m/s². Default 1.5 m/s²: a vehicle arriving at
    /// 0.3 m/s and stopped over 3 cm decelerates by v²/(2d) = 1.5 m/s², while an AUV's own
    /// manoeuvres stay well below (a 1.5 m/s turn at 3 °/s is 0.08 m/s²; full-thrust surge
    /// acceleration of a REMUS-class hull is a few tenths of a m/s²).
    pub contact_threshold_mps2: f64,
}

impl ImuParams {
    /// Navigation-grade accelerometers of [T13]: 5·10⁻⁵ g bias; 50 µg/√Hz (as recalled).
    #[must_use]
    pub fn navigation_grade() -> Self {
        Self {
            rate_hz: 100.0,
            bias_sigma_mps2: 5e-5 * STANDARD_GRAVITY_MPS2,
            noise_density_mps2_per_sqrt_hz: 50e-6 * STANDARD_GRAVITY_MPS2,
            contact_threshold_mps2: 1.5,
        }
    }

    /// MEMS accelerometers [XS]: 60 µg/√Hz; bias 1 mg (as recalled).
    #[must_use]
    pub fn mems() -> Self {
        Self {
            rate_hz: 100.0,
            bias_sigma_mps2: 1e-3 * STANDARD_GRAVITY_MPS2,
            noise_density_mps2_per_sqrt_hz: 60e-6 * STANDARD_GRAVITY_MPS2,
            contact_threshold_mps2: 1.5,
        }
    }
}

/// Periodic USBL position fixes from a transceiver at a known place (a ship, a station).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UsblParams {
    /// Fix rate, Hz.
    pub rate_hz: f64,
    /// Time from the acoustic fix to its arrival on the vehicle, s.
    pub latency_s: f64,
    /// Noise floor per axis, m (1σ).
    pub sigma_floor_m: f64,
    /// Noise growing with the slant range, per axis: σ = floor + fraction · range.
    pub sigma_range_fraction: f64,
    /// The transceiver's position in the world NED frame, m.
    pub transceiver_position: Vector3<f64>,
}

impl UsblParams {
    /// A mid-range USBL from a ship at the origin: 1 fix per 2 s, 1 s latency (two-way travel
    /// plus processing and the acoustic modem relay to the vehicle), σ = 0.1 m + 0.5 % of the
    /// range — between the high-end 0.1 % and the low-cost 3.5 % of [USBL].
    #[must_use]
    pub fn mid_range() -> Self {
        Self {
            rate_hz: 0.5,
            latency_s: 1.0,
            sigma_floor_m: 0.1,
            sigma_range_fraction: 0.005,
            transceiver_position: Vector3::zeros(),
        }
    }
}

/// The navigation error the vehicle starts with (its launch fix was off).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InitialError {
    /// Onboard minus true position at the start, NED, m.
    pub position_offset_m: Vector3<f64>,
    /// Added to the AHRS heading bias for the whole run, rad.
    pub heading_bias_rad: f64,
}

/// The vehicle's dead-reckoning filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterParams {
    /// Horizontal position σ per axis at the start, m.
    pub initial_sigma_m: f64,
    /// Growth of the horizontal σ per axis per metre travelled (dimensionless).
    pub sigma_growth_per_m: f64,
    /// Time constant of the current estimate (bottom track − water track, low-passed), s.
    pub current_time_constant_s: f64,
    /// How far back position history is kept for latent fixes, s.
    pub history_s: f64,
}

/// CEP50 of a circular 2-D Gaussian is 1.1774 σ (σ per axis): √(2 ln 2).
pub const CEP50_PER_SIGMA: f64 = 1.177_410_022_515_474_5;

impl FilterParams {
    /// A filter whose σ grows like the class's claimed drift (CEP per metre → σ per axis).
    #[must_use]
    pub fn for_drift(claimed_drift_cep: f64) -> Self {
        Self {
            initial_sigma_m: 0.5,
            sigma_growth_per_m: claimed_drift_cep / CEP50_PER_SIGMA,
            current_time_constant_s: 30.0,
            history_s: 30.0,
        }
    }
}

/// Everything the onboard navigation of one vehicle needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavParams {
    pub class: NavClass,
    pub ahrs: AhrsParams,
    pub dvl: DvlParams,
    pub depth: DepthParams,
    pub gyro: GyroParams,
    pub imu: ImuParams,
    /// Periodic position fixes; `None`: dead reckoning only.
    pub usbl: Option<UsblParams>,
    pub initial_error: InitialError,
    pub filter: FilterParams,
    /// The horizontal drift the class claims, as CEP50 of the error over the distance travelled
    /// (dead reckoning without fixes). The model check compares the simulated drift to it.
    pub claimed_drift_cep: f64,
}

/// [T13]'s sea-trial figure for a DVL-aided RLG INS: 0.2 % of the distance travelled, CEP.
pub const MID_GRADE_DRIFT_CEP: f64 = 0.002;
/// [HR10]: a calibrated DVL + magnetic compass dead reckoning, below 1 % of the track length.
pub const MAGNETIC_DRIFT_CEP: f64 = 0.01;

impl NavParams {
    /// The defaults of a class.
    #[must_use]
    pub fn for_class(class: NavClass) -> Self {
        match class {
            NavClass::MidGradeDvlIns => {
                let gyro = GyroParams::rlg();
                Self {
                    class,
                    ahrs: AhrsParams::gyrocompass(gyro.bias_sigma_rad_s, DEFAULT_LATITUDE_RAD),
                    dvl: DvlParams::rdi_1200khz(),
                    depth: DepthParams::digiquartz_100m(),
                    gyro,
                    imu: ImuParams::navigation_grade(),
                    usbl: None,
                    initial_error: InitialError::default(),
                    filter: FilterParams::for_drift(MID_GRADE_DRIFT_CEP),
                    claimed_drift_cep: MID_GRADE_DRIFT_CEP,
                }
            }
            NavClass::MagneticDvl => Self {
                class,
                ahrs: AhrsParams::magnetic(),
                dvl: DvlParams::rdi_1200khz(),
                depth: DepthParams::digiquartz_100m(),
                gyro: GyroParams::mems(),
                imu: ImuParams::mems(),
                usbl: None,
                initial_error: InitialError::default(),
                filter: FilterParams::for_drift(MAGNETIC_DRIFT_CEP),
                claimed_drift_cep: MAGNETIC_DRIFT_CEP,
            },
            NavClass::Rov => Self {
                class,
                ahrs: AhrsParams::magnetic(),
                dvl: DvlParams::nortek_dvl1000(),
                depth: DepthParams::digiquartz_100m(),
                gyro: GyroParams::mems(),
                imu: ImuParams::mems(),
                usbl: Some(UsblParams::mid_range()),
                initial_error: InitialError::default(),
                filter: FilterParams::for_drift(MAGNETIC_DRIFT_CEP),
                claimed_drift_cep: MAGNETIC_DRIFT_CEP,
            },
            NavClass::Exact => Self {
                class,
                ahrs: AhrsParams {
                    heading_reference: HeadingReference::Gyrocompass,
                    rate_hz: f64::INFINITY,
                    roll_pitch_sigma_rad: 0.0,
                    heading_sigma_rad: 0.0,
                    heading_bias_sigma_rad: 0.0,
                    heading_random_walk_rad_per_sqrt_s: 0.0,
                },
                dvl: DvlParams {
                    rate_hz: f64::INFINITY,
                    scale_factor_sigma: 0.0,
                    bias_sigma_mps: 0.0,
                    bottom_sigma_mps: 0.0,
                    water_sigma_mps: 0.0,
                    max_altitude_m: f64::INFINITY,
                    min_altitude_m: 0.0,
                },
                depth: DepthParams {
                    rate_hz: f64::INFINITY,
                    sigma_m: 0.0,
                    bias_m: 0.0,
                },
                gyro: GyroParams {
                    rate_hz: f64::INFINITY,
                    bias_sigma_rad_s: 0.0,
                    noise_density_rad_s_per_sqrt_hz: 0.0,
                },
                imu: ImuParams {
                    rate_hz: f64::INFINITY,
                    bias_sigma_mps2: 0.0,
                    noise_density_mps2_per_sqrt_hz: 0.0,
                    contact_threshold_mps2: 1.5,
                },
                usbl: None,
                initial_error: InitialError::default(),
                filter: FilterParams {
                    initial_sigma_m: 0.0,
                    sigma_growth_per_m: 0.0,
                    current_time_constant_s: 30.0,
                    history_s: 30.0,
                },
                claimed_drift_cep: 0.0,
            },
        }
    }

    /// Check that every number is usable: rates > 0 (∞ allowed: sampled at every call),
    /// standard deviations and time constants ≥ 0 and finite.
    pub fn validate(&self) -> Result<(), NavParamError> {
        let rates = [
            ("ahrs.rate_hz", self.ahrs.rate_hz),
            ("dvl.rate_hz", self.dvl.rate_hz),
            ("depth.rate_hz", self.depth.rate_hz),
            ("gyro.rate_hz", self.gyro.rate_hz),
            ("imu.rate_hz", self.imu.rate_hz),
        ];
        for (field, value) in rates {
            if value.is_nan() || value <= 0.0 {
                return Err(NavParamError::NotPositive { field, value });
            }
        }
        let mut non_negative = vec![
            ("ahrs.roll_pitch_sigma_rad", self.ahrs.roll_pitch_sigma_rad),
            ("ahrs.heading_sigma_rad", self.ahrs.heading_sigma_rad),
            (
                "ahrs.heading_bias_sigma_rad",
                self.ahrs.heading_bias_sigma_rad,
            ),
            (
                "ahrs.heading_random_walk_rad_per_sqrt_s",
                self.ahrs.heading_random_walk_rad_per_sqrt_s,
            ),
            ("dvl.scale_factor_sigma", self.dvl.scale_factor_sigma),
            ("dvl.bias_sigma_mps", self.dvl.bias_sigma_mps),
            ("dvl.bottom_sigma_mps", self.dvl.bottom_sigma_mps),
            ("dvl.water_sigma_mps", self.dvl.water_sigma_mps),
            ("dvl.min_altitude_m", self.dvl.min_altitude_m),
            ("depth.sigma_m", self.depth.sigma_m),
            ("gyro.bias_sigma_rad_s", self.gyro.bias_sigma_rad_s),
            (
                "gyro.noise_density_rad_s_per_sqrt_hz",
                self.gyro.noise_density_rad_s_per_sqrt_hz,
            ),
            ("imu.bias_sigma_mps2", self.imu.bias_sigma_mps2),
            (
                "imu.noise_density_mps2_per_sqrt_hz",
                self.imu.noise_density_mps2_per_sqrt_hz,
            ),
            (
                "imu.contact_threshold_mps2",
                self.imu.contact_threshold_mps2,
            ),
            ("filter.initial_sigma_m", self.filter.initial_sigma_m),
            ("filter.sigma_growth_per_m", self.filter.sigma_growth_per_m),
            (
                "filter.current_time_constant_s",
                self.filter.current_time_constant_s,
            ),
            ("filter.history_s", self.filter.history_s),
            ("claimed_drift_cep", self.claimed_drift_cep),
        ];
        if let Some(u) = &self.usbl {
            non_negative.extend([
                ("usbl.latency_s", u.latency_s),
                ("usbl.sigma_floor_m", u.sigma_floor_m),
                ("usbl.sigma_range_fraction", u.sigma_range_fraction),
            ]);
            if !(u.rate_hz.is_finite() && u.rate_hz > 0.0) {
                return Err(NavParamError::NotPositive {
                    field: "usbl.rate_hz",
                    value: u.rate_hz,
                });
            }
        }
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(NavParamError::Negative { field, value });
            }
        }
        if self.dvl.max_altitude_m.is_nan() || self.dvl.max_altitude_m <= self.dvl.min_altitude_m {
            return Err(NavParamError::AltitudeWindow {
                min: self.dvl.min_altitude_m,
                max: self.dvl.max_altitude_m,
            });
        }
        let finite = [
            ("depth.bias_m", self.depth.bias_m),
            (
                "initial_error.heading_bias_rad",
                self.initial_error.heading_bias_rad,
            ),
        ];
        for (field, value) in finite {
            if !value.is_finite() {
                return Err(NavParamError::NotFinite { field, value });
            }
        }
        if !self
            .initial_error
            .position_offset_m
            .iter()
            .all(|x| x.is_finite())
        {
            return Err(NavParamError::NotFinite {
                field: "initial_error.position_offset_m",
                value: f64::NAN,
            });
        }
        Ok(())
    }
}

/// A navigation parameter that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NavParamError {
    #[error("{field} = {value}: must be > 0")]
    NotPositive { field: &'static str, value: f64 },
    #[error("{field} = {value}: must be finite and ≥ 0")]
    Negative { field: &'static str, value: f64 },
    #[error("{field} = {value}: must be finite")]
    NotFinite { field: &'static str, value: f64 },
    #[error(
        "dvl altitude window [{min}, {max}] m is empty: max_altitude_m must exceed min_altitude_m"
    )]
    AltitudeWindow { min: f64, max: f64 },
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every class's defaults validate, and names round-trip.
    #[test]
    fn class_defaults_are_valid() {
        for class in NavClass::ALL {
            let p = NavParams::for_class(class);
            assert_eq!(p.validate(), Ok(()), "{class:?}");
            assert_eq!(NavClass::from_name(class.name()), Some(class));
        }
        assert_eq!(NavClass::from_name("nope"), None);
    }

    /// [TW04]'s gyrocompass heading error: 0.03 °/h at 45° is 0.03 / (15.041 · cos 45°) rad
    /// ≈ 0.162°.
    #[test]
    fn gyrocompass_heading_error_from_gyro_bias() {
        let a = AhrsParams::gyrocompass(deg_per_hour(0.03), DEFAULT_LATITUDE_RAD);
        // Ω_E in °/h: 360° per sidereal day of 23.9345 h.
        let earth_deg_per_h = 360.0 / 23.934_47;
        let expected_rad = 0.03 / (earth_deg_per_h * std::f64::consts::FRAC_1_SQRT_2);
        assert!((a.heading_bias_sigma_rad - expected_rad).abs() < 1e-6 * expected_rad);
        assert!((a.heading_bias_sigma_rad.to_degrees() - 0.162).abs() < 0.001);
    }

    #[test]
    fn bad_numbers_are_refused() {
        let mut p = NavParams::for_class(NavClass::MidGradeDvlIns);
        p.dvl.bottom_sigma_mps = -1.0;
        assert!(matches!(
            p.validate(),
            Err(NavParamError::Negative {
                field: "dvl.bottom_sigma_mps",
                ..
            })
        ));
        let mut p = NavParams::for_class(NavClass::MidGradeDvlIns);
        p.dvl.max_altitude_m = 0.1;
        assert!(matches!(
            p.validate(),
            Err(NavParamError::AltitudeWindow { .. })
        ));
        let mut p = NavParams::for_class(NavClass::MidGradeDvlIns);
        p.gyro.rate_hz = 0.0;
        assert!(p.validate().is_err());
    }
}
