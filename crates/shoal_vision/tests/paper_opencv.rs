//! PPHT against OpenCV itself.
//!
//! Invariant checked: on the thinned edge image of paper-style frames (θ = 30°, R = 10 m,
//! β = 0° and 35°), our PPHT returns exactly the segments, in the same order, that OpenCV's
//! `cv2.HoughLinesP(img, 1, π/360, threshold, minLineLength, maxLineGap)` returned on the same
//! image (OpenCV 5.1.0 from the opencv-python-headless wheel, IPP disabled with
//! `cv2.ipp.setUseIPP(False)` — with IPP OpenCV runs Intel's own transform instead). To
//! regenerate: save `detect_lines(..).skeleton` as PNG and run that call on it.
#![allow(clippy::unwrap_used)]

use nalgebra::{Translation3, UnitQuaternion, Vector3};
use shoal_math::pattern::PatternGeometry;
use shoal_math::{Camera, Intrinsics, Pose};
use shoal_optics::paper_style::{PaperStyle, draw};
use shoal_vision::Target;
use shoal_vision::paper::hough::{HoughParams, Segment, hough_lines_p};
use shoal_vision::paper::{PaperParams, detect_lines};

type Case = (&'static str, i32, i32, i32, &'static [Segment]);

const OPENCV: &[Case] = &[
    (
        "a",
        50,
        100,
        10,
        &[
            [470, 448, 928, 570],
            [1105, 540, 1450, 448],
            [470, 632, 812, 540],
            [1108, 540, 1450, 632],
            [1119, 544, 1448, 632],
            [472, 632, 801, 544],
            [991, 571, 1104, 540],
            [826, 537, 927, 510],
        ],
    ),
    (
        "a",
        83,
        133,
        40,
        &[
            [470, 448, 928, 570],
            [470, 632, 929, 509],
            [991, 571, 1450, 448],
            [991, 509, 1450, 632],
            [993, 510, 1448, 632],
            [992, 570, 1448, 448],
        ],
    ),
    (
        "a",
        117,
        167,
        70,
        &[
            [470, 448, 927, 570],
            [991, 571, 1450, 448],
            [991, 509, 1450, 632],
            [470, 632, 929, 509],
        ],
    ),
    (
        "a",
        150,
        200,
        100,
        &[
            [470, 448, 927, 570],
            [991, 571, 1450, 448],
            [470, 632, 929, 509],
            [991, 509, 1450, 632],
        ],
    ),
    (
        "b",
        50,
        100,
        10,
        &[
            [986, 571, 1382, 443],
            [579, 452, 933, 570],
            [578, 628, 841, 540],
            [1091, 543, 1381, 637],
        ],
    ),
    (
        "b",
        83,
        133,
        40,
        &[
            [986, 571, 1381, 443],
            [578, 452, 933, 570],
            [578, 628, 934, 509],
            [986, 509, 1382, 637],
        ],
    ),
    (
        "b",
        117,
        167,
        70,
        &[
            [578, 452, 896, 558],
            [986, 571, 1381, 443],
            [993, 511, 1382, 637],
            [578, 628, 934, 509],
        ],
    ),
    (
        "b",
        150,
        200,
        100,
        &[
            [578, 452, 841, 540],
            [986, 571, 1381, 443],
            [986, 509, 1382, 637],
            [578, 628, 934, 509],
        ],
    ),
];

#[test]
fn ppht_equals_opencv_houghlinesp() {
    let cam = Camera::pinhole(Intrinsics::centred(1920, 1080, 5600.0)).unwrap();
    let pattern = PatternGeometry::paper(0.11, 30f64.to_radians()).unwrap();
    for (name, beta) in [("a", 0.0f64), ("b", 35.0)] {
        let truth = Pose::from_parts(
            Translation3::new(0.0, 0.0, 10.0),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), beta.to_radians()),
        );
        let img = draw(&cam, &pattern, &truth, &PaperStyle::default()).unwrap();
        let target = Target::new(cam, pattern.clone(), 450.0);
        let det = detect_lines(&img, &target, &PaperParams::default()).unwrap();
        for &(case, t, l, g, expected) in OPENCV.iter().filter(|c| c.0 == name) {
            let ours = hough_lines_p(&det.skeleton, &HoughParams::paper(t, l, g));
            assert_eq!(
                ours, expected,
                "frame {case}, threshold {t}, length {l}, gap {g}"
            );
        }
    }
}
