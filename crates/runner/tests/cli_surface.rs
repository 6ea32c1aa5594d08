//! The command line's surface, checked against its one clap definition: shell completions
//! (every shell; bash's script parses with `bash -n`), the man pages (every subcommand), the
//! README's command table (every command), `flexarm schema` (the JSON Schema, the Markdown
//! reference), and an error cause printed once by every command that reads a file.

use std::path::Path;

use clap::CommandFactory;
use serde_json::Value;

use crate::common;

use common::flexarm;

/// Every command path: `run`, `analyze vm-map`, … (hidden `help` left out).
fn command_paths() -> Vec<String> {
    fn walk(cmd: &clap::Command, prefix: &str, out: &mut Vec<String>) {
        for sub in cmd.get_subcommands() {
            let path = if prefix.is_empty() {
                sub.get_name().to_owned()
            } else {
                format!("{prefix} {}", sub.get_name())
            };
            if sub.has_subcommands() {
                walk(sub, &path, out);
            } else {
                out.push(path);
            }
        }
    }
    let mut out = Vec::new();
    walk(&flexarm::cli::Cli::command(), "", &mut out);
    out
}

fn stdout(args: &[&str]) -> String {
    let o = flexarm(args);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).expect("utf-8")
}

#[test]
fn completions_for_every_shell_and_bash_parses_them() {
    for shell in ["bash", "zsh", "fish", "powershell", "elvish"] {
        let script = stdout(&["completions", shell]);
        assert!(script.contains("flexarm"), "{shell}");
        for cmd in command_paths() {
            let last = cmd.rsplit(' ').next().expect("name");
            assert!(script.contains(last), "{shell} completes `{cmd}`");
        }
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("flexarm.bash");
    std::fs::write(&file, stdout(&["completions", "bash"])).expect("write");
    let check = std::process::Command::new("bash")
        .arg("-n")
        .arg(&file)
        .output()
        .expect("bash runs");
    assert!(
        check.status.success(),
        "bash -n: {}",
        String::from_utf8_lossy(&check.stderr)
    );
    let bad = flexarm(&["completions", "tcsh"]);
    assert_eq!(
        bad.status.code(),
        Some(2),
        "an unknown shell is a usage error"
    );
}

#[test]
fn the_man_page_lists_every_subcommand_and_man_out_writes_one_page_each() {
    // roff writes `-` as `\-`.
    let page = stdout(&["man"]).replace("\\-", "-");
    assert!(
        page.starts_with(".ie") || page.contains(".TH flexarm"),
        "roff"
    );
    for cmd in flexarm::cli::Cli::command().get_subcommands() {
        assert!(
            page.contains(cmd.get_name()),
            "the man page lists `{}`",
            cmd.get_name()
        );
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("man");
    stdout(&["man", "--out", out.to_str().expect("utf-8")]);
    assert!(out.join("flexarm.1").exists());
    for cmd in command_paths() {
        let page = out.join(format!("flexarm-{}.1", cmd.replace(' ', "-")));
        assert!(page.exists(), "{}", page.display());
    }
}

#[test]
fn the_readme_command_table_lists_every_command() {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md"))
            .expect("README.md");
    let rows: Vec<&str> = readme
        .lines()
        .filter(|l| l.starts_with("| `flexarm "))
        .collect();
    for cmd in command_paths() {
        let head = format!("| `flexarm {cmd}");
        assert!(
            rows.iter().any(|r| r
                .strip_prefix(&head)
                .is_some_and(|rest| rest.starts_with(' ') || rest.starts_with('`'))),
            "README's command table lists `flexarm {cmd}`"
        );
    }
    assert!(rows.len() >= command_paths().len());
}

#[test]
fn schema_prints_the_json_schema_and_the_reference() {
    let schema: Value = serde_json::from_str(&stdout(&["schema"])).expect("JSON");
    assert!(
        schema["$schema"]
            .as_str()
            .is_some_and(|s| s.contains("draft-07"))
    );
    for section in [
        "sim",
        "arm",
        "motor",
        "delay",
        "controller",
        "case",
        "expect",
    ] {
        assert!(
            schema["properties"].get(section).is_some(),
            "the schema has [{section}]"
        );
    }
    let md = stdout(&["schema", "--markdown"]);
    assert!(md.starts_with("# Scene files"));
    for section in [
        "`[sim]`",
        "`[[controller]]`",
        "`[[arm.segment]]`",
        "Tutorial",
    ] {
        assert!(md.contains(section), "{section}");
    }
}

/// Each failing command prints one `error:` line naming the cause once.
#[test]
fn a_missing_file_is_one_error_line_with_its_cause_once() {
    for args in [
        vec!["run", "no/such/scene.toml"],
        vec!["check", "no/such/scene.toml"],
        vec!["identify", "no/such/scene.toml"],
        vec!["report", "no/such/scene.toml", "--out", "no/such/dir"],
        vec!["sweep-summary", "no/such/sweep.jsonl"],
        vec!["diff", "no/such/a.json", "no/such/b.json"],
    ] {
        let o = flexarm(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.starts_with("error: "), "{args:?}: {stderr}");
        assert_eq!(
            stderr.matches("No such file or directory").count(),
            1,
            "{args:?}: {stderr}"
        );
    }
}
