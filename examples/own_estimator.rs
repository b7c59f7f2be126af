//! Use the VIOVG estimator (`shoal_vision`) on your own images, and the renderer
//! (`shoal_optics`) to make test images, from Rust.
//!
//! Without arguments it renders the frame file `examples/frames/paper_10m.toml` (the paper's
//! 1920×1080, f = 5600 px camera facing its 110 mm pattern 10 m away in c = 0.15 m⁻¹ water) with
//! the file's sensor model, writes the image as PNG to the system's temporary folder, reads it
//! back as any image of yours would be read, estimates the pattern's pose in it and compares the
//! result with the pose the frame file says.
//!
//! With one argument, `FRAME.toml`, it does the same with that frame file. With more,
//! `FRAME.toml IMAGE...`, it estimates the pose in each of your images with the
//! camera and pattern of `FRAME.toml` (its `[camera]` and `[pattern]` tables).
//!
//! Run it with:
//!
//! ```text
//! cargo run --release -p shoal_sim --example own_estimator
//! cargo run --release -p shoal_sim --example own_estimator -- examples/frames/yawed45_coastal.toml
//! cargo run --release -p shoal_sim --example own_estimator -- examples/frames/paper_10m.toml my.png
//! ```

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use shoal_math::Pose;
use shoal_vision::{Mode, Target};
use shoal_world::frame::load_frame;

fn describe(pose: &Pose) -> String {
    let t = pose.translation.vector;
    // ZYX Euler angles of camera_from_pattern: about the camera's x, y, z axes (OpenCV frame).
    let (ax, ay, az) = pose.rotation.euler_angles();
    format!(
        "t = [{:.4}, {:.4}, {:.4}] m, rotation about x, y, z = ({:.2}, {:.2}, {:.2}) deg",
        t.x,
        t.y,
        t.z,
        ax.to_degrees(),
        ay.to_degrees(),
        az.to_degrees()
    )
}

fn estimate_file(
    image_path: &Path,
    target: &Target,
) -> Result<Option<Pose>, Box<dyn std::error::Error>> {
    let image = image::open(image_path)
        .map_err(|e| format!("{}: cannot read the image: {e}", image_path.display()))?
        .to_rgb8();
    match shoal_vision::estimate(&image, target, Mode::Default) {
        Ok(e) => {
            println!(
                "{}: {}",
                image_path.display(),
                describe(&e.camera_from_pattern)
            );
            println!(
                "  wing-lights reprojection RMS {:.3} px, {} beam lines",
                e.reprojection_rms_px,
                e.lines.len()
            );
            Ok(Some(e.camera_from_pattern))
        }
        Err(why) => {
            println!("{}: no pose ({why})", image_path.display());
            Ok(None)
        }
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("own_estimator: error: {e}");
            ExitCode::from(2)
        }
    }
}

fn run() -> Result<ExitCode, Box<dyn std::error::Error>> {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    let frame_path = args.first().cloned().unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/frames/paper_10m.toml")
    });
    let frame = load_frame(&frame_path)?;
    // What the estimator needs to know: the camera, the pattern's geometry and its wavelength.
    let target = Target::new(
        frame.camera,
        frame.pattern.geometry.clone(),
        frame.pattern.wavelength_nm,
    );

    if args.len() > 1 {
        let mut all_read = true;
        for image_path in &args[1..] {
            if let Err(e) = estimate_file(image_path, &target) {
                println!("{e}");
                all_read = false;
            }
        }
        return Ok(if all_read {
            ExitCode::SUCCESS
        } else {
            ExitCode::FAILURE
        });
    }

    // No images given: render one from the frame file.
    let scene = frame.scene(&frame_path)?;
    let (sensor, seed) = frame
        .sensor
        .map_or((shoal_optics::SensorParams::default(), 1), |s| {
            (s.params, s.seed)
        });
    let image = shoal_optics::render(&scene, &frame.camera, &sensor, seed);
    let image_path = std::env::temp_dir().join("shoal_own_estimator.png");
    image
        .save(&image_path)
        .map_err(|e| format!("{}: cannot write the image: {e}", image_path.display()))?;
    println!(
        "rendered {} ({}×{})",
        image_path.display(),
        image.width(),
        image.height()
    );
    let truth = frame.pose.ok_or("the frame file has no [pose]")?;
    println!("truth: {}", describe(&truth));
    if let Some(est) = estimate_file(&image_path, &target)? {
        let dt = (est.translation.vector - truth.translation.vector).norm();
        let dr = (est.rotation.inverse() * truth.rotation).angle();
        println!(
            "error: {:.1} mm in position ({:.3} % of the range), {:.3} deg in attitude",
            dt * 1e3,
            100.0 * dt / truth.translation.vector.norm(),
            dr.to_degrees()
        );
    }
    Ok(ExitCode::SUCCESS)
}
