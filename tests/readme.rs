//! The README's tour is what the program prints: every ```` ```console ```` block of README.md
//! is run, command by command and block after block, in one scratch folder where `datasets/`
//! is the repository's, and each command's output (stdout, then stderr) must match the lines
//! under it. A line `...` stands for any number of lines; durations (`0.47 s`) and ingest
//! timestamps are compared masked. `SOILBIN_BLESS=1 cargo test --test cli readme` rewrites the
//! blocks from the program's output (at most the first 10 and last 3 lines of a long output,
//! all of it in a ```` ```console full ```` block).

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// One command of a tour block and the output lines the README shows under it.
#[derive(Debug)]
struct Shown {
    command: String,
    lines: Vec<String>,
}

/// The console blocks of a README: (line index of the opening fence, index of the closing
/// fence, whether the block shows whole outputs (```` ```console full ````), commands).
type Block = (usize, usize, bool, Vec<Shown>);

fn blocks(text: &[&str]) -> Vec<Block> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let fence = text[i].trim_end();
        if fence == "```console" || fence == "```console full" {
            let full = fence.ends_with("full");
            let start = i;
            let mut cmds: Vec<Shown> = Vec::new();
            i += 1;
            while i < text.len() && text[i].trim_end() != "```" {
                let line = text[i];
                if let Some(cmd) = line.strip_prefix("$ ") {
                    cmds.push(Shown {
                        command: cmd.to_string(),
                        lines: Vec::new(),
                    });
                } else if let Some(c) = cmds.last_mut() {
                    c.lines.push(line.to_string());
                }
                i += 1;
            }
            out.push((start, i, full, cmds));
        }
        i += 1;
    }
    out
}

/// A line with durations and timestamps masked.
fn mask(line: &str) -> String {
    let mut out = String::new();
    let words: Vec<&str> = line.split(' ').collect();
    for (k, w) in words.iter().enumerate() {
        if k > 0 {
            out.push(' ');
        }
        let next_is_s = words
            .get(k + 1)
            .is_some_and(|n| n.starts_with('s') && n.len() <= 2);
        let core = w.trim_start_matches('(');
        let is_number = !core.is_empty()
            && core.chars().all(|c| c.is_ascii_digit() || c == '.')
            && core.contains('.');
        let is_stamp = w.len() == 20 && w.ends_with('Z') && w.as_bytes().get(10) == Some(&b'T');
        if (is_number && next_is_s) || is_stamp {
            out.push_str(if is_stamp { "<time>" } else { "<secs>" });
        } else {
            out.push_str(w);
        }
    }
    out
}

/// Whether `actual` matches `shown`, where a `...` line matches any run of lines.
fn matches(shown: &[String], actual: &[String]) -> bool {
    fn go(s: &[String], a: &[String]) -> bool {
        match s.first() {
            None => a.is_empty(),
            Some(l) if l.trim() == "..." => (0..=a.len()).any(|k| go(&s[1..], &a[k..])),
            Some(l) => !a.is_empty() && mask(l) == mask(&a[0]) && go(&s[1..], &a[1..]),
        }
    }
    go(shown, actual)
}

fn run(dir: &Path, command: &str) -> Vec<String> {
    let args: Vec<&str> = command.split_whitespace().collect();
    assert_eq!(args[0], "soilbin", "a tour command runs soilbin: {command}");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_soilbin"))
        .args(&args[1..])
        .current_dir(dir)
        .output()
        .expect("run soilbin");
    let mut lines: Vec<String> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(str::to_string)
        .collect();
    lines.extend(
        String::from_utf8_lossy(&o.stderr)
            .lines()
            .map(str::to_string),
    );
    lines
}

#[test]
fn the_readme_tour_is_what_the_program_prints() {
    let path = root().join("README.md");
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let dir = tempfile::tempdir().unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(root().join("datasets"), dir.path().join("datasets")).unwrap();
    let bless = std::env::var_os("SOILBIN_BLESS").is_some();
    let mut rewritten: Vec<String> = Vec::new();
    let mut copied = 0;
    let mut failures = Vec::new();
    let found = blocks(&lines);
    assert!(found.len() >= 5, "the README has its tour blocks");
    for (start, end, full, cmds) in &found {
        rewritten.extend(lines[copied..=*start].iter().map(|s| s.to_string()));
        for c in cmds {
            let actual = run(dir.path(), &c.command);
            rewritten.push(format!("$ {}", c.command));
            if bless {
                if actual.len() > 14 && !full {
                    rewritten.extend(actual[..10].iter().cloned());
                    rewritten.push("...".into());
                    rewritten.extend(actual[actual.len() - 3..].iter().cloned());
                } else {
                    rewritten.extend(actual.iter().cloned());
                }
            } else if !matches(&c.lines, &actual) {
                failures.push(format!(
                    "$ {}\nREADME shows:\n{}\nthe program prints:\n{}",
                    c.command,
                    c.lines.join("\n"),
                    actual.join("\n")
                ));
            }
        }
        copied = *end;
    }
    rewritten.extend(lines[copied..].iter().map(|s| s.to_string()));
    if bless {
        std::fs::write(&path, rewritten.join("\n") + "\n").unwrap();
        return;
    }
    assert!(
        failures.is_empty(),
        "README.md's tour is stale (SOILBIN_BLESS=1 cargo test --test cli readme regenerates it):\n\n{}",
        failures.join("\n\n")
    );
}

#[test]
fn masks_and_ellipses_match_what_they_should() {
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    assert!(matches(
        &s(&["fit of 60 runs", "...", "wrote fit.json in 0.47 s"]),
        &s(&["fit of 60 runs", "a", "b", "wrote fit.json in 1.02 s"])
    ));
    assert!(!matches(
        &s(&["fit of 60 runs", "wrote fit.json in 0.47 s"]),
        &s(&["fit of 61 runs", "wrote fit.json in 0.47 s"])
    ));
    assert_eq!(
        mask("2011-06-loose  12  2026-12-15T20:36:38Z  0.1.0"),
        "2011-06-loose  12  <time>  0.1.0"
    );
}
