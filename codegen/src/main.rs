//! `cargo run -p codegen -- generate | check | report [--root DIR]`.

use std::process::ExitCode;

/// The command (`generate` when none is given) and the `--root DIR` of the arguments, in
/// any order; anything else is an error naming it.
fn parse_args(args: &[String]) -> Result<(String, Option<std::path::PathBuf>), String> {
    let mut command = None;
    let mut root = None;
    let mut rest = args.iter();
    while let Some(arg) = rest.next() {
        if arg == "--root" {
            let dir = rest.next().ok_or("--root needs a directory")?;
            if root.replace(std::path::PathBuf::from(dir)).is_some() {
                return Err("--root given twice".into());
            }
        } else if arg.starts_with('-') {
            return Err(format!(
                "unknown option {arg:?}; the only option is --root DIR"
            ));
        } else if let Some(first) = command.replace(arg.clone()) {
            return Err(format!("one command only, got {first:?} and {arg:?}"));
        }
    }
    Ok((command.unwrap_or_else(|| "generate".into()), root))
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // `--root DIR` points the generator at another copy of the workspace (used by tests).
    let (command, root) = match parse_args(&args) {
        Ok((command, root)) => (command, root.unwrap_or_else(codegen::workspace_root)),
        Err(message) => {
            eprintln!("{message}; usage: codegen [generate | check | report] [--root DIR]");
            return ExitCode::from(2);
        }
    };
    let result = match command.as_str() {
        "generate" => codegen::write_all(&root).map(|written| {
            if written.is_empty() {
                println!("generated/ is up to date");
            }
            for w in written {
                println!("wrote {}", w.display());
            }
            ExitCode::SUCCESS
        }),
        "check" => codegen::stale_files(&root).map(|stale| {
            if stale.is_empty() {
                println!("generated/ is up to date with codegen/layouts");
                ExitCode::SUCCESS
            } else {
                for s in &stale {
                    eprintln!("stale: {}", s.display());
                }
                eprintln!("run `cargo run -p codegen -- generate` and commit the result");
                ExitCode::FAILURE
            }
        }),
        "report" => codegen::generate_all(&root).map(|files| {
            for f in files.iter().filter(|f| !f.op_counts.is_empty()) {
                println!("{}", f.path.display());
                for (name, ops) in &f.op_counts {
                    println!("  {name:40} {ops}");
                }
            }
            ExitCode::SUCCESS
        }),
        other => {
            eprintln!("unknown command {other:?}; use generate, check or report");
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::parse_args;

    fn parse(args: &[&str]) -> Result<(String, Option<std::path::PathBuf>), String> {
        parse_args(&args.iter().map(|a| a.to_string()).collect::<Vec<_>>())
    }

    /// `--root DIR` before or after the command; no command is `generate`; an extra command,
    /// an unknown option or a `--root` without its directory is an error (`--root DIR check`
    /// had regenerated the files instead of checking them).
    #[test]
    fn the_command_and_root_are_read_in_any_order() {
        let check_in = |dir: &str| Ok(("check".to_string(), Some(dir.into())));
        assert_eq!(parse(&["check", "--root", "cg"]), check_in("cg"));
        assert_eq!(parse(&["--root", "cg", "check"]), check_in("cg"));
        assert_eq!(parse(&[]), Ok(("generate".to_string(), None)));
        assert_eq!(
            parse(&["--root", "cg"]),
            Ok(("generate".to_string(), Some("cg".into())))
        );
        assert!(parse(&["check", "generate"]).is_err());
        assert!(parse(&["check", "--force"]).is_err());
        assert!(parse(&["check", "--root"]).is_err());
        assert!(parse(&["--root", "a", "--root", "b"]).is_err());
    }
}
