//! Profiles (signals of time) of a scenario: a number or a `{ kind = …, … }` table resolved to a
//! [`Profile`], table files read once and checked against the run, and the sections made of
//! named profiles (`[base_motion]`, `[disturbances]`, `[control.open_loop]`).

use super::parse::{DEG, R, Resolver};
use super::raw::{Named, RawProfile, RawProfileTable, RawSineTerm};
use super::table::read_table;
use crate::input::{Number, quoted, value_at};
use crate::model::Model;
use crate::profiles::{
    BaseMotionProfiles, CubicSpline, END_LOAD_COMPONENTS, EndLoadProfiles, JointTorqueProfiles,
    Profile, SineTerm,
};

/// The kinds of profile tables and the fields each takes (besides `kind`).
const KINDS: [(&str, &[&str]); 6] = [
    ("constant", &["value"]),
    ("step", &["before", "after", "time"]),
    ("ramp", &["from", "to", "start", "end"]),
    (
        "sine",
        &["amplitude", "frequency", "phase", "phase_deg", "offset"],
    ),
    ("sines", &["offset", "rate", "terms"]),
    ("table", &["file", "column"]),
];

impl Resolver {
    /// A profile written at `path`, its values in the unit of the key, multiplied by `scale`
    /// (π/180 for a `_deg` key).
    pub(super) fn profile(&mut self, path: &str, raw: RawProfile, scale: f64) -> R<Profile> {
        let t = match raw {
            RawProfile::Number(x) => return Ok(Profile::Constant(x * scale)),
            RawProfile::Table(t) => t,
        };
        self.fields_of_kind(path, &t)?;
        let required = |key: &str, x: Option<Number>| {
            x.map(|x| x.0)
                .ok_or_else(|| self.err(format!("{path}.{key}"), "(missing)", "required field"))
        };
        let at = |key: &str| format!("{path}.{key}");
        let p = match t.kind.as_str() {
            "constant" => Profile::Constant(required("value", t.value)?),
            "step" => Profile::Step {
                before: t.before.map_or(0.0, |x| x.0),
                after: required("after", t.after)?,
                time: self.non_negative(&at("time"), Number(required("time", t.time)?))?,
            },
            "ramp" => self.ramp(path, &t)?,
            "sine" => Profile::Sines {
                offset: t.offset.map_or(0.0, |x| x.0),
                rate: 0.0,
                terms: vec![self.sine_term(
                    path,
                    t.amplitude,
                    t.frequency,
                    t.phase,
                    t.phase_deg,
                )?],
            },
            "sines" => self.sines(path, *t)?,
            _ => {
                let file = t.file.as_deref();
                let file = file.ok_or_else(|| self.err(at("file"), "(missing)", "required field"));
                let column = t.column.as_deref();
                let column =
                    column.ok_or_else(|| self.err(at("column"), "(missing)", "required field"));
                self.table_profile(path, file?, column?)?
            }
        };
        Ok(p.scaled(scale))
    }

    /// Refuses an unknown kind, and a field that the table's kind does not take.
    fn fields_of_kind(&self, path: &str, t: &RawProfileTable) -> R<()> {
        let Some((_, allowed)) = KINDS.iter().find(|(kind, _)| *kind == t.kind) else {
            let kinds: Vec<String> = KINDS.iter().map(|(k, _)| format!("{k:?}")).collect();
            return Err(self.err(
                format!("{path}.kind"),
                quoted(&t.kind),
                format!("must be one of {}", kinds.join(", ")),
            ));
        };
        let table = value_at(&self.doc, path).and_then(|v| v.as_table());
        let given = table.into_iter().flat_map(|t| t.keys());
        match given
            .filter(|key| *key != "kind")
            .find(|key| !allowed.contains(&key.as_str()))
        {
            None => Ok(()),
            Some(key) => {
                let field = format!("{path}.{key}");
                Err(self.err(
                    &field,
                    self.written(&field),
                    format!(
                        "unknown field for kind {:?} (expected one of: {}; see docs/scenario-format.md)",
                        t.kind,
                        allowed.join(", ")
                    ),
                ))
            }
        }
    }

    fn ramp(&self, path: &str, t: &RawProfileTable) -> R<Profile> {
        let missing = |key: &str| self.err(format!("{path}.{key}"), "(missing)", "required field");
        let start = match t.start {
            Some(x) => self.non_negative(&format!("{path}.start"), x)?,
            None => 0.0,
        };
        let end = t.end.ok_or_else(|| missing("end"))?.0;
        if end <= start {
            return Err(self.err(
                format!("{path}.end"),
                format!("{end}"),
                format!("must be > start ({start})"),
            ));
        }
        Ok(Profile::Ramp {
            from: t.from.map_or(0.0, |x| x.0),
            to: t.to.ok_or_else(|| missing("to"))?.0,
            start,
            end,
        })
    }

    fn sines(&self, path: &str, t: RawProfileTable) -> R<Profile> {
        let terms = t.terms.unwrap_or_default();
        let terms = terms
            .into_iter()
            .enumerate()
            .map(
                |(
                    i,
                    RawSineTerm {
                        amplitude,
                        frequency,
                        phase,
                        phase_deg,
                    },
                )| {
                    let at = format!("{path}.terms[{i}]");
                    self.sine_term(&at, Some(amplitude), Some(frequency), phase, phase_deg)
                },
            )
            .collect::<R<Vec<SineTerm>>>()?;
        Ok(Profile::Sines {
            offset: t.offset.map_or(0.0, |x| x.0),
            rate: t.rate.map_or(0.0, |x| x.0),
            terms,
        })
    }

    /// One sine term at `path`: amplitude, frequency (Hz, >= 0), phase in rad or `phase_deg`.
    fn sine_term(
        &self,
        path: &str,
        amplitude: Option<Number>,
        frequency: Option<Number>,
        phase: Option<Number>,
        phase_deg: Option<Number>,
    ) -> R<SineTerm> {
        let missing =
            |key: &str, reason: &str| self.err(format!("{path}.{key}"), "(missing)", reason);
        let frequency = frequency.ok_or_else(|| missing("frequency", "required field (Hz)"))?;
        let phase = match (phase, phase_deg) {
            (Some(_), Some(d)) => {
                return Err(self.err(
                    format!("{path}.phase_deg"),
                    format!("{}", d.0),
                    "give phase or phase_deg, not both",
                ));
            }
            (p, d) => p.map(|p| p.0).or(d.map(|d| d.0 * DEG)).unwrap_or(0.0),
        };
        Ok(SineTerm {
            amplitude: amplitude
                .ok_or_else(|| missing("amplitude", "required field"))?
                .0,
            frequency: self.non_negative(&format!("{path}.frequency"), frequency)?,
            phase,
        })
    }

    /// The natural cubic spline of `column` of table file `file`, which must cover the run.
    fn table_profile(&mut self, path: &str, file: &str, column: &str) -> R<Profile> {
        let field = format!("{path}.file");
        let full = self.existing_file(&field, file, "table")?;
        if !self.tables.contains_key(&full) {
            let t = read_table(&full, &field)?;
            self.tables.insert(full.clone(), t);
        }
        let t = &self.tables[&full];
        let Some(y) = t.column(column) else {
            return Err(self.err(
                format!("{path}.column"),
                quoted(column),
                format!(
                    "no column of that name in {file} (columns: {})",
                    t.names[1..].join(", ")
                ),
            ));
        };
        let time = t.time();
        let (t0, t1) = (time[0], time[time.len() - 1]);
        let duration = self.duration;
        if t0 > 0.0 || t1 < duration {
            return Err(self.err(
                field,
                quoted(file),
                format!(
                    "table covers t = {t0} to {t1} s; it must cover the whole run, 0 to {duration} s"
                ),
            ));
        }
        let spline = CubicSpline::natural(time.to_vec(), y.to_vec())
            .expect("a validated table makes a spline");
        Ok(Profile::Table { spline, scale: 1.0 })
    }

    /// Profiles keyed by name in `section` (`NAME`, or `NAME_deg` when `angles`), one slot per
    /// entry of `names`; an unknown key is an error listing `names`.
    pub(super) fn named_profiles(
        &mut self,
        section: &str,
        raw: Named<RawProfile>,
        names: &[String],
        what: &str,
        angles: bool,
    ) -> R<Vec<Option<Profile>>> {
        let mut out: Vec<Option<Profile>> = vec![None; names.len()];
        for (key, v) in raw {
            let path = format!("{section}.{key}");
            let (name, scale) = match key.strip_suffix("_deg") {
                Some(base) if angles && names.iter().any(|n| n == base) => (base, DEG),
                _ => (key.as_str(), 1.0),
            };
            let Some(i) = names.iter().position(|n| n == name) else {
                let hint = if angles {
                    " (a NAME_deg key takes degrees)"
                } else {
                    ""
                };
                return Err(self.err(
                    &path,
                    self.written(&path),
                    format!("no {what} of that name (valid: {}){hint}", names.join(", ")),
                ));
            };
            if out[i].is_some() {
                return Err(self.err(
                    &path,
                    self.written(&path),
                    format!("{name} is given twice (as {name} and {name}_deg)"),
                ));
            }
            out[i] = Some(self.profile(&path, v, scale)?);
        }
        Ok(out)
    }

    /// `[base_motion]`: channels named by the model's base angles (also `NAME_deg`) and `x`, `y`,
    /// `z` (the position of point a in G); only smooth profiles.
    pub(super) fn base_motion(
        &mut self,
        model: &Model,
        raw: Named<RawProfile>,
    ) -> R<BaseMotionProfiles> {
        let mut channels: Vec<String> = model.base.angles.to_vec();
        channels.extend(["x", "y", "z"].map(String::from));
        let keys: Vec<String> = raw.keys().cloned().collect();
        let profiles =
            self.named_profiles("base_motion", raw, &channels, "base-motion channel", true)?;
        let mut motion = BaseMotionProfiles::fixed();
        for (i, profile) in profiles.into_iter().enumerate() {
            let Some(profile) = profile else { continue };
            if !profile.is_smooth() {
                let degrees = format!("{}_deg", channels[i]);
                let key = keys.iter().find(|k| **k == channels[i] || **k == degrees);
                let field = format!("base_motion.{}", key.map_or("", |k| k.as_str()));
                return Err(self.err(
                    &field,
                    self.written(&field),
                    "base motion needs consistent rates and accelerations: use a constant, \
                     \"sine\", \"sines\" or \"table\"",
                ));
            }
            if i < 3 {
                motion.angles[i] = profile;
            } else {
                motion.position[i - 3] = profile;
            }
        }
        Ok(motion)
    }

    /// `[end_loads.POINT]`: per load point of the model, `force_x`, `force_y`, `force_z` (N) and
    /// `moment_x`, `moment_y`, `moment_z` (N m), G components, each a profile (omitted: 0).
    pub(super) fn end_loads(
        &mut self,
        model: &Model,
        raw: Named<Named<RawProfile>>,
    ) -> R<EndLoadProfiles> {
        let points: Vec<String> = model.load_points.iter().map(|p| p.name.clone()).collect();
        let components: Vec<String> = END_LOAD_COMPONENTS.iter().map(|c| c.to_string()).collect();
        let mut out = EndLoadProfiles {
            per_entry: vec![None; 6 * points.len()],
        };
        for (point, entries) in raw {
            let path = format!("end_loads.{point}");
            let Some(k) = points.iter().position(|p| *p == point) else {
                let valid = if points.is_empty() {
                    "the model has no [[load_points]]".to_string()
                } else {
                    format!("valid: {}", points.join(", "))
                };
                return Err(self.err(
                    &path,
                    self.written(&path),
                    format!("no load point of that name ({valid})"),
                ));
            };
            let profiles =
                self.named_profiles(&path, entries, &components, "load component", false)?;
            for (c, p) in profiles.into_iter().enumerate() {
                out.per_entry[6 * k + c] = p;
            }
        }
        Ok(out)
    }

    /// `[disturbances]`: an external torque profile (N m) per joint coordinate.
    pub(super) fn disturbances(
        &mut self,
        model: &Model,
        raw: Named<RawProfile>,
    ) -> R<JointTorqueProfiles> {
        let coordinates: Vec<String> = model.coordinates().iter().map(|c| c.to_string()).collect();
        Ok(JointTorqueProfiles {
            per_joint: self.named_profiles(
                "disturbances",
                raw,
                &coordinates,
                "joint coordinate",
                false,
            )?,
        })
    }
}
