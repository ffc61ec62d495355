//! `dirocc profile-diff A.json B.json [C.json …]`: each profile's per-pass
//! (and per-scope) median against the first's, as a markdown table of
//! times and ratios, then what makes the comparison suspect: passes only
//! some profiles ran, and the settings, device and provenance fields that
//! differ (design.md §6). The GPU bench builds its ratio tables with it.

use crate::error::{Error, Result};
use clap::Args;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(Args, Debug, Clone)]
pub struct ProfileDiffArgs {
    /// Profiles written by `--profile`; the first is the baseline (A), each
    /// other one gets a column of its medians and its ratio to A.
    #[arg(required = true, num_args = 2.., value_name = "PROFILE.json")]
    pub profiles: Vec<PathBuf>,
    /// Column labels, comma-separated, one per profile (default: file names).
    #[arg(long, value_delimiter = ',')]
    pub labels: Option<Vec<String>>,
}

pub fn run(args: &ProfileDiffArgs) -> Result<String> {
    let labels = match &args.labels {
        Some(l) if l.len() != args.profiles.len() => {
            return Err(Error::Invalid(format!(
                "--labels names {} columns for {} profiles",
                l.len(),
                args.profiles.len()
            )))
        }
        Some(l) => l.clone(),
        None => args
            .profiles
            .iter()
            .map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default())
            .collect(),
    };
    let mut profiles = Vec::new();
    for (path, label) in args.profiles.iter().zip(labels) {
        // A FIFO would block the read for ever.
        if let Some(what) = crate::error::not_a_regular_file(path, "a profile") {
            return Err(Error::file(path, what));
        }
        let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, e))?;
        let json: Value = serde_json::from_str(&text).map_err(|e| Error::file(path, format!("not JSON: {e}")))?;
        let timed = Timed::of(&json)
            .ok_or_else(|| Error::file(path, "not a dirocc profile (no summary.passes)"))?
            .map_err(|e| Error::file(path, e))?;
        profiles.push(Profile { label, json, timed });
    }
    Ok(diff_markdown(&profiles))
}

pub struct Profile {
    pub label: String,
    pub json: Value,
    pub timed: Timed,
}

/// A profile's summary: medians by row name (passes, scopes as
/// `pass/scope` right after their pass, then the frame), in its order.
pub struct Timed {
    pub rows: Vec<(String, f64, bool)>,
    /// Row of each name: lookups stay linear in the passes (a profile of
    /// 200k passes took over a minute when each was a scan).
    index: std::collections::HashMap<String, usize>,
}

const FRAME_ROW: &str = "frame (gpu)";

impl Timed {
    /// The summary's passes, each followed by its scopes, then the frame.
    /// None without `summary.passes`; an entry without a name or a numeric
    /// `median_ms` is an error naming it (it used to be skipped, the table
    /// showing "—" and the exit 0).
    pub fn of(profile: &Value) -> Option<std::result::Result<Timed, String>> {
        let summary = &profile["summary"];
        let entries = |key: &str, list: &[Value]| -> std::result::Result<Vec<(String, f64, bool)>, String> {
            let entry = |(i, e): (usize, &Value)| {
                let name = e["name"].as_str().ok_or_else(|| format!("summary.{key}[{i}] has no name"))?;
                let ms = e["median_ms"]
                    .as_f64()
                    .ok_or_else(|| format!("summary.{key}[{i}] ({name}): median_ms is not a number"))?;
                Ok((name.to_string(), ms, e["from_warmup"].as_bool().unwrap_or(false)))
            };
            list.iter().enumerate().map(entry).collect()
        };
        let passes = summary["passes"].as_array()?;
        Some((|| {
            let passes = entries("passes", passes)?;
            let scopes = entries("scopes", summary["scopes"].as_array().map(Vec::as_slice).unwrap_or_default())?;
            let pass_of = |s: &(String, f64, bool)| s.0.split_once('/').map_or("", |(p, _)| p).to_string();
            let mut by_pass: std::collections::HashMap<String, Vec<(String, f64, bool)>> = Default::default();
            for s in &scopes {
                by_pass.entry(pass_of(s)).or_default().push(s.clone());
            }
            let listed: std::collections::HashSet<String> = passes.iter().map(|p| p.0.clone()).collect();
            let mut rows: Vec<(String, f64, bool)> = Vec::new();
            for p in passes {
                let own = by_pass.remove(&p.0).unwrap_or_default();
                rows.push(p);
                rows.extend(own);
            }
            // Scopes of a pass the summary does not list (a hand-edited profile) still count.
            rows.extend(scopes.into_iter().filter(|s| !listed.contains(&pass_of(s))));
            rows.extend(summary["frame_median_ms"].as_f64().map(|ms| (FRAME_ROW.to_string(), ms, false)));
            let mut index = std::collections::HashMap::new();
            for (i, r) in rows.iter().enumerate() {
                index.entry(r.0.clone()).or_insert(i);
            }
            Ok(Timed { rows, index })
        })())
    }

    fn median(&self, name: &str) -> Option<(f64, bool)> {
        self.index.get(name).map(|&i| (self.rows[i].1, self.rows[i].2))
    }
}

/// B/A with three decimals; "—" where A is 0 (a ratio of nothing).
fn ratio(b: f64, a: f64) -> String {
    if a > 0.0 {
        format!("{:.3}", b / a)
    } else {
        "—".into()
    }
}

fn ms(v: Option<(f64, bool)>) -> String {
    match v {
        Some((ms, warmup)) => format!("{ms:.3}{}", if warmup { " (warmup)" } else { "" }),
        None => "—".into(),
    }
}

/// The table, then the passes not every profile ran, then the differing
/// settings, device and provenance fields.
pub fn diff_markdown(profiles: &[Profile]) -> String {
    let (base, others) = profiles.split_first().expect("profile-diff takes at least two profiles");
    let mut names: Vec<String> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for p in profiles {
        for (n, _, _) in &p.timed.rows {
            if seen.insert(n.as_str()) {
                names.push(n.clone());
            }
        }
    }
    // The frame row last, whatever order the passes came in.
    names.retain(|n| n != FRAME_ROW);
    names.push(FRAME_ROW.into());

    let mut out = format!("| pass | {} ms |", base.label);
    let mut rule = String::from("|---|---|");
    for o in others {
        out += &format!(" {} ms | {} / {} |", o.label, o.label, base.label);
        rule += "---|---|";
    }
    out += &format!("\n{rule}\n");
    let mut partial = Vec::new();
    for name in &names {
        let a = base.timed.median(name);
        out += &format!("| {name} | {} |", ms(a));
        for o in others {
            let b = o.timed.median(name);
            let r = match (a, b) {
                (Some(a), Some(b)) => ratio(b.0, a.0),
                _ => "—".into(),
            };
            out += &format!(" {} | {r} |", ms(b));
        }
        out += "\n";
        let missing: Vec<&str> =
            profiles.iter().filter(|p| p.timed.median(name).is_none()).map(|p| p.label.as_str()).collect();
        if !missing.is_empty() {
            partial.push(format!("- `{name}`: not in {}", missing.join(", ")));
        }
    }
    if !partial.is_empty() {
        out += "\nPasses not in every profile (no ratio):\n\n";
        out += &(partial.join("\n") + "\n");
    }
    let differing = differing_fields(profiles);
    if differing.is_empty() {
        out += "\nSettings, device and provenance agree.\n";
    } else {
        out += "\nSettings, device and provenance that differ:\n\n";
        out += &format!("| field | {} |\n|---|{}\n", labels(profiles), "---|".repeat(profiles.len()));
        for (field, values) in differing {
            out += &format!("| {field} | {} |\n", values.join(" | "));
        }
    }
    out
}

fn labels(profiles: &[Profile]) -> String {
    profiles.iter().map(|p| p.label.as_str()).collect::<Vec<_>>().join(" | ")
}

/// Fields that always differ between two runs, so they flag nothing.
const EXPECTED_TO_DIFFER: [&str; 1] = ["provenance.date_utc"];

/// Leaf fields of `settings`, `device` and `provenance` whose values are
/// not the same in every profile (a field one lacks counts as differing).
fn differing_fields(profiles: &[Profile]) -> Vec<(String, Vec<String>)> {
    let flat: Vec<BTreeMap<String, String>> = profiles
        .iter()
        .map(|p| {
            let mut m = BTreeMap::new();
            for key in ["settings", "device", "provenance"] {
                flatten(key, &p.json[key], &mut m);
            }
            m
        })
        .collect();
    let mut keys: Vec<&String> = flat.iter().flat_map(|m| m.keys()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .filter(|k| !EXPECTED_TO_DIFFER.contains(&k.as_str()))
        .filter_map(|k| {
            let values: Vec<Option<&String>> = flat.iter().map(|m| m.get(k)).collect();
            let same = values.iter().all(|v| *v == values[0]);
            (!same).then(|| (k.clone(), values.iter().map(|v| v.cloned().unwrap_or_else(|| "—".into())).collect()))
        })
        .collect()
}

/// `a.b.c = value` for every leaf (arrays are leaves: a camera position is one value).
fn flatten(prefix: &str, v: &Value, out: &mut BTreeMap<String, String>) {
    match v {
        Value::Object(m) => {
            for (k, v) in m {
                flatten(&format!("{prefix}.{k}"), v, out);
            }
        }
        Value::Null => {}
        Value::String(s) => {
            out.insert(prefix.to_string(), s.clone());
        }
        other => {
            out.insert(prefix.to_string(), other.to_string());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn profile(label: &str, passes: &[(&str, f64)], frame: f64, method: &str) -> Profile {
        let json = json!({
            "settings": {"method": method, "width": 64},
            "provenance": {"git_commit": "abc", "date_utc": label},
            "summary": {
                "frame_median_ms": frame,
                "passes": passes.iter().filter(|p| !p.0.contains('/'))
                    .map(|(n, ms)| json!({"name": n, "median_ms": ms})).collect::<Vec<_>>(),
                "scopes": passes.iter().filter(|p| p.0.contains('/'))
                    .map(|(n, ms)| json!({"name": n, "median_ms": ms})).collect::<Vec<_>>(),
            },
        });
        let timed = Timed::of(&json).unwrap().unwrap();
        Profile { label: label.into(), json, timed }
    }

    /// A summary entry whose median is not a number is refused by name
    /// (it was skipped: "—" in the table, exit 0), and a FIFO given as a
    /// profile is refused before it is read (the read blocked for ever).
    #[test]
    fn bad_profiles_are_refused_not_shown_as_missing() {
        let json = json!({"summary": {"passes": [{"name": "gbuffer", "median_ms": "2.0"}]}});
        let err = Timed::of(&json).unwrap().err().unwrap();
        assert!(err.contains("summary.passes[0] (gbuffer): median_ms is not a number"), "{err}");
        #[cfg(unix)]
        {
            let dir = std::env::temp_dir().join(format!("dirocc-diff-{}", std::process::id()));
            std::fs::create_dir_all(&dir).unwrap();
            let fifo = dir.join("fifo.json");
            let made = std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
            assert!(made, "mkfifo");
            let args = ProfileDiffArgs { profiles: vec![fifo.clone(), fifo.clone()], labels: None };
            let err = run(&args).unwrap_err().to_string();
            assert!(err.contains("fifo.json") && err.contains("a FIFO"), "{err}");
            std::fs::remove_dir_all(&dir).ok();
        }
    }

    #[test]
    fn ratios_missing_passes_and_differing_settings() {
        let a = profile("a", &[("gbuffer", 2.0), ("voxel_mips", 4.0), ("voxel_mips/level 1", 3.0)], 10.0, "ao");
        let b = profile("b", &[("gbuffer", 3.0), ("resolve", 1.0), ("voxel_mips/level 1", 1.5)], 12.5, "multi");
        let md = diff_markdown(&[a, b]);
        let row = |name: &str| md.lines().find(|l| l.starts_with(&format!("| {name} |"))).unwrap_or("").to_string();
        assert_eq!(row("gbuffer"), "| gbuffer | 2.000 | 3.000 | 1.500 |");
        assert_eq!(row("voxel_mips/level 1"), "| voxel_mips/level 1 | 3.000 | 1.500 | 0.500 |");
        assert_eq!(row("voxel_mips"), "| voxel_mips | 4.000 | — | — |");
        assert_eq!(row("resolve"), "| resolve | — | 1.000 | — |");
        assert_eq!(row("frame (gpu)"), "| frame (gpu) | 10.000 | 12.500 | 1.250 |");
        assert!(md.contains("- `voxel_mips`: not in b") && md.contains("- `resolve`: not in a"), "{md}");
        assert!(row("settings.method").ends_with("| ao | multi |"), "{md}");
        assert!(!md.contains("date_utc") && !md.contains("settings.width"), "{md}");
    }
}
