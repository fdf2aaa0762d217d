//! The predicted motion as an OpenSim motion file (`.mot`), with the coordinate names and sign
//! conventions of OpenSim's gait2392 / gait2354 models, so the file can be loaded onto those
//! models in the OpenSim GUI (File ▸ Load Motion) or used as a reference for their tools.
//!
//! # File format
//!
//! The OpenSim header form of the OpenSim documentation ("Motion (.mot) Files" and "Storage (.sto)
//! Files", opensimconfluence.atlassian.net/wiki/spaces/OpenSim/pages/53089415 and …/53089996):
//! a name line, then `version=1`, `nRows=N` (data rows), `nColumns=M` (including the time
//! column), `inDegrees=yes` (rotational columns in degrees), optional free text lines, and
//! `endheader`; then one tab-separated line of column labels starting with `time`, and one
//! tab-separated line of numbers per row. Numbers are written in Rust's shortest round-trip
//! notation, so reading them back gives the very same `f64`. The rows are the samples given
//! (for a run folder, trajectory.csv's): the same documentation says a `.mot` time column is
//! uniformly spaced, unlike a `.sto`'s; the simulation's samples are uniform except the last
//! interval, which ends at the run's final state (the end of the plant step that found its
//! last event).
//!
//! # Coordinates and signs
//!
//! Relied on: the model file `gait2392_simbody.osim` of the OpenSim distribution (as stored in
//! `chrisdembia/opensim-pythonwrap`, `OpenSim/Examples/Gait2392_Simbody/gait2392_simbody.osim`).
//! There the ground frame has x forward, y up and z to the subject's right (the right hip sits
//! at +z); `ground_pelvis` rotates the pelvis by `pelvis_tilt` about the ground z axis and
//! translates it by `pelvis_tx` along x and `pelvis_ty` along y; `hip_flexion_r/l` rotate the
//! femur about the pelvis z axis (range ±120°); `knee_angle_r/l` rotate the tibia about the
//! femur z axis with range −120°…+10°, so **flexion is negative**; `ankle_angle_r/l` rotate the
//! talus about an axis close to +z (−0.105, −0.174, 0.979), **dorsiflexion positive**. A
//! positive rotation about +z is counter-clockwise seen from the right, the very convention of
//! the sagittal7 model (DESIGN.md), so no angle changes sign:
//!
//! | column | from q (sagittal7) |
//! |---|---|
//! | `pelvis_tilt` | φ = θ_hat − τ (deg); τ the pelvic tilt offset, default 5° |
//! | `pelvis_tx`, `pelvis_ty` | (x, y) − R(φ)·h (m); h the hip centre in the pelvis frame |
//! | `hip_flexion_r/l` | hip + τ (deg) = the clinical hip flexion of `joint_angles.csv` |
//! | `knee_angle_r/l` | knee (deg): model and gait2392 both negative in flexion |
//! | `ankle_angle_r/l` | ankle (deg): both dorsiflexion positive, 0 with the sole ⟂ shank |
//!
//! **The pelvis.** The model has no pelvis segment: its root is the hip point (x, y) and the HAT
//! (head-arms-trunk) angle θ_hat. The pelvis is taken as rigidly fixed to the HAT, tilted
//! anteriorly by τ relative to the HAT axis — the same assumption the clinical hip angle makes
//! (`subject::convention`, thesis 3.1: the pelvis's average 5° anterior tilt). Anterior tilt is
//! clockwise seen from the right, hence φ = θ_hat − τ and a negative `pelvis_tilt` for an upright
//! trunk. The femur's absolute angle θ_hat + hip then gives hip_flexion = (θ_hat + hip) − φ =
//! hip + τ. OpenSim's pelvis origin is not at the hip: gait2392 puts the right and left hip
//! centres at h = (−0.0707, −0.0661) m (x, y; ±0.0835 m in z) in the pelvis frame, so the pelvis
//! translation is chosen to put that hip centre on the model's hip point. Segment lengths are
//! not exported: on a gait2392 body of another size the feet will not meet the ground exactly
//! where the model's did (scale the OpenSim model to the subject first). The gait2392 knee also
//! slides the tibia with the knee angle; the planar model's knee is a pin. The frontal and
//! transverse coordinates (pelvis_list, hip_adduction, …) are not written: OpenSim keeps their
//! default values (0).

use crate::model::NQ;
use crate::subject::convention::DEFAULT_PELVIC_TILT_OFFSET_DEG;
use std::fmt::Write as _;

/// The column labels, in order: time, then the nine coordinates.
pub const COLUMNS: [&str; 10] = [
    "time",
    "pelvis_tx",
    "pelvis_ty",
    "pelvis_tilt",
    "hip_flexion_r",
    "knee_angle_r",
    "ankle_angle_r",
    "hip_flexion_l",
    "knee_angle_l",
    "ankle_angle_l",
];

/// The hip joint centre in gait2392's pelvis frame, (x, y) (m): `location_in_parent` of the
/// `hip_r` and `hip_l` joints, (−0.0707, −0.0661, ±0.0835).
pub const GAIT2392_HIP_IN_PELVIS_M: [f64; 2] = [-0.0707, -0.0661];

/// How the sagittal7 coordinates become OpenSim coordinates (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotMapping {
    /// τ: the pelvis's anterior tilt relative to the HAT axis (deg), as in
    /// [`crate::subject::ClinicalOptions::pelvic_tilt_offset_deg`]. Default 5°.
    pub pelvic_tilt_offset_deg: f64,
    /// h: the hip centre in the OpenSim pelvis frame, (x, y) (m). Default gait2392's.
    pub hip_in_pelvis_m: [f64; 2],
}

impl Default for MotMapping {
    fn default() -> Self {
        MotMapping {
            pelvic_tilt_offset_deg: DEFAULT_PELVIC_TILT_OFFSET_DEG,
            hip_in_pelvis_m: GAIT2392_HIP_IN_PELVIS_M,
        }
    }
}

/// R(φ)·h: `h` rotated counter-clockwise by `phi` (rad).
fn rotate(phi: f64, h: [f64; 2]) -> [f64; 2] {
    let (s, c) = libm::sincos(phi);
    [c * h[0] - s * h[1], s * h[0] + c * h[1]]
}

impl MotMapping {
    /// The nine coordinate values (columns 2..=10 of [`COLUMNS`]) of the model pose `q`.
    pub fn coordinates(&self, q: &[f64; NQ]) -> [f64; 9] {
        let tau = self.pelvic_tilt_offset_deg.to_radians();
        let phi = q[2] - tau;
        let r = rotate(phi, self.hip_in_pelvis_m);
        [
            q[0] - r[0],
            q[1] - r[1],
            phi.to_degrees(),
            q[3].to_degrees() + self.pelvic_tilt_offset_deg,
            q[4].to_degrees(),
            q[5].to_degrees(),
            q[6].to_degrees() + self.pelvic_tilt_offset_deg,
            q[7].to_degrees(),
            q[8].to_degrees(),
        ]
    }

    /// The model pose q of nine coordinate values; the inverse of [`MotMapping::coordinates`]
    /// (up to rounding).
    pub fn pose(&self, c: &[f64; 9]) -> [f64; NQ] {
        let tau = self.pelvic_tilt_offset_deg.to_radians();
        let phi = c[2].to_radians();
        let r = rotate(phi, self.hip_in_pelvis_m);
        [
            c[0] + r[0],
            c[1] + r[1],
            phi + tau,
            (c[3] - self.pelvic_tilt_offset_deg).to_radians(),
            c[4].to_radians(),
            c[5].to_radians(),
            (c[6] - self.pelvic_tilt_offset_deg).to_radians(),
            c[7].to_radians(),
            c[8].to_radians(),
        ]
    }
}

/// The motion file of poses `q_rows` at `times` (s), with the default [`MotMapping`] and the
/// name `gaitmpc`. See [`mot_text_with`].
pub fn mot_text(times: &[f64], q_rows: &[[f64; NQ]]) -> String {
    mot_text_with("gaitmpc", times, q_rows, &MotMapping::default())
}

/// The motion file named `name` of poses `q_rows` at `times` (s), mapped by `mapping`.
///
/// Rows are paired by index (a longer slice's extra rows are ignored). A row whose time or any
/// value is not finite (a diverged simulation) is left out, since OpenSim cannot read NaN; the
/// header's `nRows` counts the rows written. Line breaks in `name` become spaces.
pub fn mot_text_with(
    name: &str,
    times: &[f64],
    q_rows: &[[f64; NQ]],
    mapping: &MotMapping,
) -> String {
    let rows: Vec<(f64, [f64; 9])> = times
        .iter()
        .zip(q_rows)
        .map(|(&t, q)| (t, mapping.coordinates(q)))
        .filter(|(t, c)| t.is_finite() && c.iter().all(|v| v.is_finite()))
        .collect();
    let name = name.replace(['\r', '\n'], " ");
    let mut out = String::with_capacity(64 + rows.len() * 200);
    let _ = writeln!(out, "{name}");
    out.push_str("version=1\n");
    let _ = writeln!(out, "nRows={}", rows.len());
    let _ = writeln!(out, "nColumns={}", COLUMNS.len());
    out.push_str("inDegrees=yes\n\n");
    out.push_str("Units are S.I. units (second, meters, Newtons, ...)\n");
    out.push_str("Angles are in degrees.\n");
    let _ = writeln!(
        out,
        "Planar sagittal7 motion; pelvis_tilt is theta_hat minus a {} deg pelvic tilt offset.",
        mapping.pelvic_tilt_offset_deg
    );
    out.push_str("endheader\n");
    out.push_str(&COLUMNS.join("\t"));
    out.push('\n');
    for (t, c) in &rows {
        let _ = write!(out, "{t}");
        for v in c {
            let _ = write!(out, "\t{v}");
        }
        out.push('\n');
    }
    out
}

/// A motion file that could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {message}")]
pub struct MotError {
    /// The line (1-based).
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

fn mot_error(line: usize, message: impl Into<String>) -> MotError {
    MotError {
        line,
        message: message.into(),
    }
}

/// A parsed motion (or storage) file.
#[derive(Debug, Clone, PartialEq)]
pub struct MotTable {
    /// The first header line.
    pub name: String,
    /// `version=`, if given.
    pub version: Option<u32>,
    /// `inDegrees=yes|no`, if given.
    pub in_degrees: Option<bool>,
    /// The column labels (the first is `time`).
    pub columns: Vec<String>,
    /// The data, one row per line, as many values as columns.
    pub rows: Vec<Vec<f64>>,
}

impl MotTable {
    /// The values of the column labelled `name`, if there is one.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }

    /// Times and model poses of a file written by [`mot_text_with`] with `mapping` (the inverse
    /// of the export); an error names a missing column.
    pub fn poses(&self, mapping: &MotMapping) -> Result<Vec<(f64, [f64; NQ])>, MotError> {
        let index: Vec<usize> = COLUMNS
            .iter()
            .map(|name| {
                self.columns
                    .iter()
                    .position(|c| c == name)
                    .ok_or_else(|| mot_error(0, format!("no column {name}")))
            })
            .collect::<Result<_, _>>()?;
        Ok(self
            .rows
            .iter()
            .map(|r| {
                let mut c = [0.0; 9];
                for (k, v) in c.iter_mut().enumerate() {
                    *v = r[index[k + 1]];
                }
                (r[index[0]], mapping.pose(&c))
            })
            .collect())
    }
}

/// Reads a motion file in the OpenSim header form (see the module docs): the name line, header
/// lines up to `endheader` (`nRows`, `nColumns`, `version` and `inDegrees` are read, other lines
/// ignored), the column labels, and the rows. The row and column counts must match the header
/// where it gives them.
pub fn parse_mot(text: &str) -> Result<MotTable, MotError> {
    let mut lines = text.lines().enumerate().map(|(k, l)| (k + 1, l));
    let (_, name) = lines.next().ok_or_else(|| mot_error(1, "empty file"))?;
    let (mut n_rows, mut n_columns, mut version, mut in_degrees) = (None, None, None, None);
    let mut ended = false;
    for (line, text) in lines.by_ref() {
        let text = text.trim();
        if text == "endheader" {
            ended = true;
            break;
        }
        let Some((key, value)) = text.split_once('=') else {
            continue;
        };
        let value = value.trim();
        let number = |what: &str| {
            value
                .parse::<usize>()
                .map_err(|_| mot_error(line, format!("{what} = \"{value}\" is not a count")))
        };
        match key.trim() {
            "nRows" => n_rows = Some(number("nRows")?),
            "nColumns" => n_columns = Some(number("nColumns")?),
            "version" => version = Some(number("version")? as u32),
            "inDegrees" => {
                in_degrees = Some(match value {
                    "yes" => true,
                    "no" => false,
                    _ => return Err(mot_error(line, format!("inDegrees = \"{value}\""))),
                })
            }
            _ => {}
        }
    }
    if !ended {
        return Err(mot_error(text.lines().count(), "no endheader line"));
    }
    let (label_line, labels) = lines
        .by_ref()
        .find(|(_, l)| !l.trim().is_empty())
        .ok_or_else(|| mot_error(text.lines().count(), "no column labels"))?;
    let columns: Vec<String> = labels.split('\t').map(|c| c.trim().to_string()).collect();
    if let Some(n) = n_columns
        && n != columns.len()
    {
        return Err(mot_error(
            label_line,
            format!("{} column labels, nColumns={n}", columns.len()),
        ));
    }
    let mut rows = Vec::new();
    for (line, text) in lines {
        if text.trim().is_empty() {
            continue;
        }
        let row: Vec<f64> = text
            .split_whitespace()
            .map(|v| {
                v.parse::<f64>()
                    .map_err(|_| mot_error(line, format!("\"{v}\" is not a number")))
            })
            .collect::<Result<_, _>>()?;
        if row.len() != columns.len() {
            return Err(mot_error(
                line,
                format!("{} values, {} columns", row.len(), columns.len()),
            ));
        }
        rows.push(row);
    }
    if let Some(n) = n_rows
        && n != rows.len()
    {
        return Err(mot_error(
            label_line,
            format!("{} rows, nRows={n}", rows.len()),
        ));
    }
    Ok(MotTable {
        name: name.trim().to_string(),
        version,
        in_degrees,
        columns,
        rows,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn upright_pose_tilts_the_pelvis_forward_and_lifts_it_above_the_hip() {
        let mut q = [0.0; NQ];
        q[1] = 0.9;
        let c = MotMapping::default().coordinates(&q);
        assert!((c[2] + 5.0).abs() < 1e-12, "anterior tilt is negative");
        assert!(
            (c[3] - 5.0).abs() < 1e-12,
            "hip flexion is the clinical angle"
        );
        // The pelvis origin lies above and in front of the hip centre.
        assert!(c[1] > 0.9 + 0.05 && c[0] > 0.07, "{c:?}");
    }

    #[test]
    fn flexed_knee_is_negative() {
        let mut q = [0.0; NQ];
        q[4] = -0.5;
        let c = MotMapping::default().coordinates(&q);
        assert!((c[4] + 0.5f64.to_degrees()).abs() < 1e-12);
    }

    #[test]
    fn non_finite_rows_are_left_out_and_counts_are_checked() {
        let mut q = [[0.1; NQ]; 3];
        q[1][4] = f64::NAN;
        let text = mot_text(&[0.0, 0.1, 0.2], &q);
        let table = parse_mot(&text).unwrap();
        assert_eq!(table.rows.len(), 2);
        assert_eq!(table.column("time").unwrap(), [0.0, 0.2]);
        assert_eq!(table.in_degrees, Some(true));
        let broken = text.replace("nRows=2", "nRows=3");
        assert!(parse_mot(&broken).unwrap_err().message.contains("nRows=3"));
        let broken = text.replace("\n0.2\t", "\nx\t");
        let error = parse_mot(&broken).unwrap_err();
        assert!(error.message.contains("\"x\" is not a number"), "{error}");
        assert_eq!(error.line, text.lines().count());
        assert!(
            parse_mot("name\nnRows=1\n")
                .unwrap_err()
                .message
                .contains("endheader")
        );
    }
}
