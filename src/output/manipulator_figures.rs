//! The figures of a flexible-manipulator run, after Fig. 6 of the flexible-manipulator paper:
//! (a) active joint angles and rates, (b) passive joint angles, (c) the Cartesian coordinates of
//! each member's end frame, over time and as a path in the plane of the swing (x–z).
//!
//! Coordinates are recognized by the generator's names (`docs/flexible-manipulators.md`): active
//! `a{i}`, passive `p{i}_{j}{x|y|z}`; in-plane bending is the paper's z (`…z`), torsion and
//! out-of-plane bending the paper's x and y.

use std::path::Path;

use super::{OutputError, Panel, PlotData, Series, XyPanel, XySeries, plot_run, plot_xy};

/// A recorded run: samples of `q`, `q̇` and the end-frame positions.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ManipulatorRecord {
    /// Scenario or model name, for the titles.
    pub name: String,
    /// Coordinate names, model order.
    pub coordinates: Vec<String>,
    /// Member names of the end frames (`m1`, `m2`, …).
    pub members: Vec<String>,
    /// Sample times, s.
    pub time: Vec<f64>,
    /// Per sample: `q` (rad).
    pub q: Vec<Vec<f64>>,
    /// Per sample: `q̇` (rad/s).
    pub qd: Vec<Vec<f64>>,
    /// Per sample: per member the end-frame position `[x, y, z]` relative to point a, G, m.
    pub ends: Vec<Vec<[f64; 3]>>,
}

/// Member number of a passive coordinate `p{i}_{j}{k}` and its axis letter `k`.
fn passive(name: &str) -> Option<(&str, char)> {
    let rest = name.strip_prefix('p')?;
    let (member, tail) = rest.split_once('_')?;
    let axis = tail.chars().last()?;
    Some((member, axis))
}

impl ManipulatorRecord {
    fn column(&self, k: usize, of: &[Vec<f64>], scale: f64) -> Vec<f64> {
        of.iter().map(|row| row[k] * scale).collect()
    }

    /// Fig. 6a and 6b: active angles (deg), active rates (deg/s), in-plane passive angles per
    /// member (mrad), out-of-plane and torsion passive angles (mrad, only if any), end-frame
    /// coordinates x and z (m). Written to `path` (.png or .svg).
    pub fn plot_response(&self, path: &Path) -> Result<(), OutputError> {
        let deg = 180.0 / std::f64::consts::PI;
        let active: Vec<usize> = (0..self.coordinates.len())
            .filter(|&k| self.coordinates[k].starts_with('a'))
            .collect();
        let series = |k: usize, of: &[Vec<f64>], scale: f64, suffix: &str| Series {
            name: format!("{}{suffix}", self.coordinates[k]),
            values: self.column(k, of, scale),
        };
        let mut panels = vec![
            Panel {
                title: "Active joint angles (Fig. 6a)".into(),
                y_label: "angle (deg)".into(),
                lines: active
                    .iter()
                    .map(|&k| series(k, &self.q, deg, ""))
                    .collect(),
                dashed: vec![],
            },
            Panel {
                title: "Active joint rates (Fig. 6a)".into(),
                y_label: "rate (deg/s)".into(),
                lines: active
                    .iter()
                    .map(|&k| series(k, &self.qd, deg, "_dot"))
                    .collect(),
                dashed: vec![],
            },
        ];
        let mut out_of_plane = Vec::new();
        for member in &self.members {
            let number = member.trim_start_matches('m');
            let mut in_plane = Vec::new();
            for (k, c) in self.coordinates.iter().enumerate() {
                match passive(c) {
                    Some((m, 'z')) if m == number => in_plane.push(series(k, &self.q, 1e3, "")),
                    Some((m, _)) if m == number => out_of_plane.push(series(k, &self.q, 1e3, "")),
                    _ => {}
                }
            }
            if !in_plane.is_empty() {
                panels.push(Panel {
                    title: format!(
                        "Passive joint angles of member {number}, in-plane bending (Fig. 6b)"
                    ),
                    y_label: "angle (mrad)".into(),
                    lines: in_plane,
                    dashed: vec![],
                });
            }
        }
        if !out_of_plane.is_empty() {
            panels.push(Panel {
                title: "Passive joint angles, torsion (x) and out-of-plane bending (y)".into(),
                y_label: "angle (mrad)".into(),
                lines: out_of_plane,
                dashed: vec![],
            });
        }
        let mut coordinates = Vec::new();
        for (m, member) in self.members.iter().enumerate() {
            for (axis, label) in [(0, "x"), (2, "z")] {
                coordinates.push(Series {
                    name: format!("{label}_end_{member}"),
                    values: self.ends.iter().map(|e| e[m][axis]).collect(),
                });
            }
        }
        panels.push(Panel {
            title: "End frames, Cartesian coordinates (Fig. 6c)".into(),
            y_label: "position (m)".into(),
            lines: coordinates,
            dashed: vec![],
        });
        let data = PlotData {
            title: format!("{}: response", self.name),
            time: self.time.clone(),
            panels,
            modes: vec![],
        };
        plot_run(path, &data)
    }

    /// Fig. 6c as a path: each member's end frame in the x–z plane (equal scales), and the
    /// out-of-plane coordinate y over x (only if it moves by more than 1 µm).
    pub fn plot_end_paths(&self, path: &Path) -> Result<(), OutputError> {
        let path_of = |m: usize, a: usize, b: usize| {
            self.ends
                .iter()
                .map(|e| (e[m][a], e[m][b]))
                .collect::<Vec<_>>()
        };
        let series = |a: usize, b: usize| {
            self.members
                .iter()
                .enumerate()
                .map(|(m, name)| XySeries {
                    name: format!("end of {name}"),
                    points: path_of(m, a, b),
                    markers: false,
                })
                .collect()
        };
        let mut panels = vec![XyPanel {
            title: "End frames in the plane of the swing".into(),
            x_label: "x (m)".into(),
            y_label: "z (m)".into(),
            log_x: false,
            log_y: false,
            equal_scales: true,
            series: series(0, 2),
            vertical_lines: Vec::new(),
        }];
        let y_moves = self.ends.iter().flatten().any(|p| p[1].abs() > 1e-6);
        if y_moves {
            panels.push(XyPanel {
                title: "Out of the plane".into(),
                x_label: "x (m)".into(),
                y_label: "y (m)".into(),
                log_x: false,
                log_y: false,
                equal_scales: false,
                series: series(0, 1),
                vertical_lines: Vec::new(),
            });
        }
        plot_xy(
            path,
            &format!("{}: end-frame paths (Fig. 6c)", self.name),
            &panels,
        )
    }
}
