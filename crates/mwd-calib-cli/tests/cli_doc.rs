//! docs/cli.md, the flag reference of `mwd-calib` and `mwd-probe-sim`, is generated
//! from the tools themselves, so a flag added, renamed or re-documented in the code
//! cannot leave the reference behind: `mwd-calib`'s part is `clap-markdown` of its
//! clap `Command` (the same definition `--help` prints), `mwd-probe-sim`'s part is
//! the built binary's `--help`. This test regenerates both and compares them with the
//! file, region by region; the hand-written text around the regions is left alone.
//!
//! Regenerate after changing a command: `MWD_BLESS=1 cargo test -p mwd-calib-cli --test cli_doc`.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use clap::CommandFactory;
use std::path::PathBuf;

const REGENERATE: &str = "MWD_BLESS=1 cargo test -p mwd-calib-cli --test cli_doc";

fn cli_md() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/cli.md")
}

/// `mwd-calib`'s reference: one section per command and subcommand, from clap.
fn mwd_calib_reference() -> String {
    let command = mwd_calib_cli::cli::Cli::command();
    let options = clap_markdown::MarkdownOptions::new()
        .title("`mwd-calib`".to_string())
        .show_footer(false)
        .show_table_of_contents(true);
    clap_markdown::help_markdown_command_custom(&command, &options)
}

/// `mwd-probe-sim --help`, as a user's terminal shows it (fixed width, no colour).
fn mwd_probe_sim_reference() -> String {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mwd-probe-sim"))
        .arg("--help")
        .env("COLUMNS", "100")
        .env("NO_COLOR", "1")
        .env_remove("CLICOLOR_FORCE")
        .output()
        .expect("run mwd-probe-sim --help");
    assert!(
        out.status.success(),
        "mwd-probe-sim --help failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let help = String::from_utf8(out.stdout).expect("mwd-probe-sim --help is UTF-8");
    format!("```text\n{}\n```\n", help.trim_end())
}

fn begin(name: &str) -> String {
    format!("<!-- BEGIN GENERATED {name}: do not edit, regenerate with {REGENERATE} -->\n")
}

fn end(name: &str) -> String {
    format!("<!-- END GENERATED {name} -->\n")
}

/// The text between `name`'s markers in `doc`, and where it lies.
fn region(doc: &str, name: &str) -> (usize, usize) {
    let (b, e) = (begin(name), end(name));
    let start = doc
        .find(&b)
        .unwrap_or_else(|| panic!("docs/cli.md has no line {:?}", b.trim_end()))
        + b.len();
    let stop = doc[start..]
        .find(&e)
        .unwrap_or_else(|| panic!("docs/cli.md has no line {:?} after its BEGIN", e.trim_end()))
        + start;
    (start, stop)
}

/// The first line where `doc` and `generated` differ, for the failure message.
fn first_difference(doc: &str, generated: &str) -> String {
    let (mut d, mut g) = (doc.lines(), generated.lines());
    for n in 1.. {
        match (d.next(), g.next()) {
            (Some(a), Some(b)) if a == b => continue,
            (None, None) => break,
            (a, b) => {
                return format!(
                    "line {n} of the region: docs/cli.md has {:?}, the tool gives {:?}",
                    a.unwrap_or("<end>"),
                    b.unwrap_or("<end>")
                )
            }
        }
    }
    "trailing whitespace only".to_string()
}

#[test]
fn cli_md_is_the_tools_own_reference() {
    let path = cli_md();
    let mut doc =
        std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    let generated = [
        ("mwd-calib", mwd_calib_reference()),
        ("mwd-probe-sim", mwd_probe_sim_reference()),
    ];
    let bless = std::env::var_os("MWD_BLESS").is_some_and(|v| v == "1");
    let mut stale = Vec::new();
    for (name, text) in &generated {
        let (start, stop) = region(&doc, name);
        if doc[start..stop] != **text {
            stale.push(format!(
                "{name}: {}",
                first_difference(&doc[start..stop], text)
            ));
            doc.replace_range(start..stop, text);
        }
    }
    if stale.is_empty() {
        return;
    }
    if bless {
        // Beside the target, then renamed over it: an interrupted bless leaves the
        // old file whole.
        let tmp = path.with_extension("md.tmp");
        std::fs::write(&tmp, &doc).unwrap();
        std::fs::rename(&tmp, &path).unwrap();
        eprintln!("rewrote {} ({})", path.display(), stale.join("; "));
        return;
    }
    panic!(
        "docs/cli.md differs from the tools' command-line definitions:\n  {}\n\
         Regenerate it with:\n  {REGENERATE}",
        stale.join("\n  ")
    );
}

/// The generated reference has a section for every command and subcommand in the
/// clap `Command` tree, and each section names every flag of its command: walked
/// from the tree itself, so a command or flag the generator skipped (hidden,
/// flattened, global) is caught, not only a stale file.
#[test]
fn the_reference_names_every_command_and_flag() {
    let reference = mwd_calib_reference();
    let mut missing = Vec::new();
    let mut stack = vec![("mwd-calib".to_string(), mwd_calib_cli::cli::Cli::command())];
    let mut commands = 0;
    while let Some((path, command)) = stack.pop() {
        commands += 1;
        let heading = format!("\n## `{path}`\n");
        let Some(at) = reference.find(&heading) else {
            missing.push(format!("the section of `{path}`"));
            continue;
        };
        let rest = &reference[at + heading.len()..];
        let section = &rest[..rest.find("\n## `").unwrap_or(rest.len())];
        for arg in command.get_arguments().filter(|a| !a.is_hide_set()) {
            let name = match (arg.get_long(), arg.get_value_names()) {
                (Some(long), _) => format!("`--{long}"),
                (None, Some(names)) => format!("`<{}>", names[0]),
                (None, None) => format!("`<{}>", arg.get_id().as_str().to_uppercase()),
            };
            if !section.contains(&name) {
                missing.push(format!("{name}` in `{path}`"));
            }
        }
        for sub in command.get_subcommands() {
            stack.push((format!("{path} {}", sub.get_name()), sub.clone()));
        }
    }
    assert!(commands >= 30, "only {commands} commands walked");
    assert!(
        missing.is_empty(),
        "the reference lacks {}",
        missing.join(", ")
    );
}
