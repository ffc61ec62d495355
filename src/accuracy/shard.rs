//! `dirocc sweep --shard K/N` and `dirocc sweep --merge DIR,…`: one sweep
//! split over machines under any batch scheduler. A shard runs every N-th
//! scene × environment case (its reference, rows and decomposition stay on
//! one machine) into its own `--out`, resumable like any sweep; the merge
//! reads the shards' `rows.jsonl` and `cases.jsonl`, copies their figures
//! and writes one report.

use super::report;
use super::sweep::{short_name, Case, Row, SweepArgs};
use crate::error::{Error, Result};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// `--shard K/N`: the K-th (1-based) of N shares of a sweep's cases.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Default for Shard {
    fn default() -> Self {
        Shard { index: 1, count: 1 }
    }
}

impl Shard {
    /// Whether case number `case` (scenes × envs, in order) is this shard's.
    pub fn takes(&self, case: usize) -> bool {
        case % self.count == self.index - 1
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Parses `K/N` with 1 ≤ K ≤ N.
pub fn parse_shard(s: &str) -> std::result::Result<Shard, String> {
    let (k, n) = s.split_once('/').ok_or_else(|| format!("'{s}' is not K/N (e.g. 2/4)"))?;
    let number = |t: &str| t.trim().parse::<usize>().map_err(|_| format!("'{t}' in '{s}' is not a whole number"));
    let (index, count) = (number(k)?, number(n)?);
    if count == 0 || index == 0 || index > count {
        return Err(format!("'{s}': K must be 1 to N, and N at least 1"));
    }
    Ok(Shard { index, count })
}

const CASES: &str = "cases.jsonl";

/// Appends a finished case to `out/cases.jsonl`, what `--merge` builds the
/// report's per-case sections from.
pub fn record_case(out: &Path, case: &Case) -> Result<()> {
    let path = out.join(CASES);
    let mut file =
        std::fs::OpenOptions::new().create(true).append(true).open(&path).map_err(|e| Error::file(&path, e))?;
    writeln!(file, "{}", serde_json::to_string(case).expect("case serializes")).map_err(|e| Error::file(&path, e))
}

/// The lines of `dir/NAME` that parse, a torn last line (a killed write)
/// left out; a missing file is an error naming it.
fn json_lines<T: serde::de::DeserializeOwned>(dir: &Path, name: &str) -> Result<Vec<T>> {
    let path = dir.join(name);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::file(&path, e))?;
    let whole = if text.ends_with('\n') { &text[..] } else { &text[..text.rfind('\n').map_or(0, |i| i + 1)] };
    whole
        .lines()
        .enumerate()
        .map(|(i, l)| {
            serde_json::from_str(l)
                .map_err(|e| Error::Invalid(format!("{}: line {} is not a sweep record: {e}", path.display(), i + 1)))
        })
        .collect()
}

/// `--merge`: the shards' rows and cases as one sweep in `args.out`.
pub fn merge(args: &SweepArgs) -> Result<()> {
    let out_real = std::fs::canonicalize(&args.out).ok();
    let mut rows: Vec<Row> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    let mut cases: BTreeMap<(String, String), (Case, PathBuf)> = BTreeMap::new();
    for dir in &args.merge {
        if out_real.is_some() && std::fs::canonicalize(dir).ok() == out_real {
            return Err(Error::Invalid(format!("--out {} is one of the shards merged", args.out.display())));
        }
        // Later lines win inside a shard (a resumed case is recorded again).
        let mut own: BTreeMap<(String, String), Case> = BTreeMap::new();
        for case in json_lines::<Case>(dir, CASES)? {
            own.insert((case.scene.clone(), case.env.clone()), case);
        }
        for (key, case) in own {
            if let Some((_, other)) = cases.get(&key) {
                return Err(Error::Invalid(format!(
                    "{} / {} is in two shards, {} and {}",
                    key.0,
                    key.1,
                    other.display(),
                    dir.display()
                )));
            }
            cases.insert(key, (case, dir.clone()));
        }
        for row in json_lines::<Row>(dir, "rows.jsonl")? {
            if seen.insert(row.key.clone()) {
                rows.push(row);
            }
        }
    }
    std::fs::create_dir_all(&args.out).map_err(|e| Error::file(&args.out, e))?;
    for (case, dir) in cases.values() {
        if let Some(figure) = &case.figure {
            let (from, to) = (dir.join(figure), args.out.join(figure));
            std::fs::copy(&from, &to).map_err(|e| Error::file(&from, e))?;
        }
    }
    let seconds = cases.values().map(|(c, _)| c.seconds).sum();
    // In the sweep's own order (scenes × envs as the flags list them), as
    // one unsharded run would have written them.
    let scenes = if args.scenes.is_empty() { super::sweep::default_scenes() } else { args.scenes.clone() };
    let order: Vec<(String, String)> =
        scenes.iter().flat_map(|s| args.envs.iter().map(move |e| (short_name(s), short_name(e)))).collect();
    let place = |scene: &str, env: &str| order.iter().position(|(s, e)| s == scene && e == env).unwrap_or(order.len());
    let mut cases: Vec<Case> = cases.into_values().map(|(c, _)| c).collect();
    cases.sort_by_key(|c| place(&c.scene, &c.env));
    rows.sort_by_key(|r| place(&r.scene, &r.env));
    report::write_all(&args.out, &rows, &cases, args, seconds, None)?;
    println!(
        "sweep: merged {} rows of {} case(s) from {} shard(s); wrote {}",
        rows.len(),
        cases.len(),
        args.merge.len(),
        args.out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_are_parsed_and_refused_by_name() {
        assert_eq!(parse_shard("2/3"), Ok(Shard { index: 2, count: 3 }));
        for bad in ["0/3", "4/3", "1/0", "3", "a/2", "1/-2"] {
            let err = parse_shard(bad).unwrap_err();
            assert!(err.contains(bad), "{bad}: {err}");
        }
    }

    fn case(env: &str) -> Case {
        Case {
            scene: "s".into(),
            env: env.into(),
            reference_noise: 0.05,
            reference_rays_per_second: 1e6,
            decomposition: None,
            figure: None,
            seconds: 2.0,
        }
    }

    fn shard_dir(root: &Path, name: &str, rows: &[Row], cases: &[Case]) -> PathBuf {
        let dir = root.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        let lines = |items: Vec<String>| items.into_iter().map(|l| l + "\n").collect::<String>();
        std::fs::write(dir.join("rows.jsonl"), lines(rows.iter().map(|r| serde_json::to_string(r).unwrap()).collect()))
            .unwrap();
        for c in cases {
            record_case(&dir, c).unwrap();
        }
        dir
    }

    fn merge_args(dirs: &[&Path], out: &Path) -> SweepArgs {
        use clap::Parser;
        #[derive(Parser)]
        struct Cli {
            #[command(flatten)]
            sweep: SweepArgs,
        }
        let merge = dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(",");
        let argv = ["sweep", "--scenes", "s", "--envs", "e1,e2", "--merge", &merge, "--out", out.to_str().unwrap()];
        Cli::parse_from(argv).sweep
    }

    /// Two shards merge into the rows and cases one run would have, in the
    /// sweep's order whatever the order of the shards; a case in two shards
    /// and a shard without its cases are refused by name.
    #[test]
    fn shards_merge_in_the_sweeps_order_and_overlaps_are_refused() {
        use crate::accuracy::sweep::tests::case_row;
        let root = std::env::temp_dir().join(format!("dirocc-shards-{}", std::process::id()));
        let late = shard_dir(&root, "b", &[case_row("b1", "e2"), case_row("b2", "e2")], &[case("e2")]);
        let early = shard_dir(&root, "a", &[case_row("a1", "e1")], &[case("e1")]);
        let out = root.join("merged");
        merge(&merge_args(&[&late, &early], &out)).unwrap();
        let rows: Vec<Row> = serde_json::from_slice(&std::fs::read(out.join("rows.json")).unwrap()).unwrap();
        assert_eq!(rows.iter().map(|r| r.key.as_str()).collect::<Vec<_>>(), ["a1", "b1", "b2"]);
        let report = std::fs::read_to_string(out.join("report.md")).unwrap();
        assert!(report.contains("in 4 s"), "the cases' seconds are summed: {report}");

        let twice = shard_dir(&root, "c", &[], &[case("e1")]);
        let err = merge(&merge_args(&[&early, &twice], &root.join("m2"))).unwrap_err().to_string();
        assert!(err.contains("s / e1") && err.contains(&*twice.to_string_lossy()), "{err}");
        std::fs::remove_file(twice.join(CASES)).unwrap();
        let err = merge(&merge_args(&[&early, &twice], &root.join("m3"))).unwrap_err().to_string();
        assert!(err.contains(&*twice.join(CASES).to_string_lossy()), "{err}");
        std::fs::remove_dir_all(&root).ok();
    }

    #[test]
    fn every_case_falls_in_exactly_one_shard() {
        for count in 1..6 {
            for case in 0..17 {
                let owners = (1..=count).filter(|&index| Shard { index, count }.takes(case)).count();
                assert_eq!(owners, 1, "case {case} of {count} shards");
            }
        }
    }
}
