//! The ROS 2 command-line protocol (`--ros-args -r __node:=x -r __ns:=/y -r a:=b -p k:=v --params-file f`),
//! parsed by hand: it is a few flags, and using it keeps node binaries runnable exactly like ROS 2 nodes.

use std::path::PathBuf;

use crate::RuntimeError;

/// What `--ros-args` said. Arguments before `--ros-args` (or after a closing `--`) are the node's own.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    pub node_name: Option<String>,
    pub namespace: Option<String>,
    /// `from:=to` topic remaps, in order.
    pub remaps: Vec<(String, String)>,
    pub params_files: Vec<PathBuf>,
    /// `-p name:=value`, value still as YAML text.
    pub params: Vec<(String, String)>,
    pub log_level: Option<String>,
    pub node_args: Vec<String>,
}

impl RosArgs {
    /// Parses `args` (without the program name).
    pub fn parse<I: IntoIterator<Item = String>>(args: I) -> Result<RosArgs, RuntimeError> {
        let mut out = RosArgs::default();
        let mut in_ros = false;
        let mut it = args.into_iter();
        while let Some(a) = it.next() {
            if !in_ros {
                if a == "--ros-args" {
                    in_ros = true;
                } else {
                    out.node_args.push(a);
                }
                continue;
            }
            let mut value_of = |flag: &str| it.next().ok_or_else(|| RuntimeError::BadArgs(format!("{flag} needs a value")));
            match a.as_str() {
                "--" => in_ros = false,
                "--ros-args" => {}
                "-r" | "--remap" => {
                    let v = value_of(&a)?;
                    let (from, to) = split_assign(&v, &a)?;
                    match from.as_str() {
                        "__node" | "__name" => out.node_name = Some(to),
                        "__ns" => out.namespace = Some(to),
                        _ => out.remaps.push((from, to)),
                    }
                }
                "-p" | "--param" => {
                    let v = value_of(&a)?;
                    out.params.push(split_assign(&v, &a)?);
                }
                "--params-file" => out.params_files.push(PathBuf::from(value_of(&a)?)),
                "--log-level" => out.log_level = Some(value_of(&a)?),
                "-e" | "--enclave" => {
                    value_of(&a)?;
                }
                other => {
                    return Err(RuntimeError::BadArgs(format!("unknown ROS argument '{other}'")));
                }
            }
        }
        Ok(out)
    }
}

fn split_assign(v: &str, flag: &str) -> Result<(String, String), RuntimeError> {
    v.split_once(":=")
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .filter(|(a, _)| !a.is_empty())
        .ok_or_else(|| RuntimeError::BadArgs(format!("{flag} expects name:=value, got '{v}'")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: &[&str]) -> Vec<String> {
        v.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn parses_the_launcher_contract() {
        let a = RosArgs::parse(s(&[
            "--own",
            "--ros-args",
            "-r",
            "__node:=plant",
            "-r",
            "__ns:=/sea",
            "--params-file",
            "/tmp/p.yaml",
            "-r",
            "command:=/x/command",
            "-p",
            "gain:=2.5",
        ]))
        .unwrap_or_default();
        assert_eq!(a.node_name.as_deref(), Some("plant"));
        assert_eq!(a.namespace.as_deref(), Some("/sea"));
        assert_eq!(a.params_files, vec![PathBuf::from("/tmp/p.yaml")]);
        assert_eq!(a.remaps, vec![("command".into(), "/x/command".into())]);
        assert_eq!(a.params, vec![("gain".into(), "2.5".into())]);
        assert_eq!(a.node_args, vec!["--own".to_string()]);
    }

    #[test]
    fn malformed_remap_is_an_error_naming_it() {
        let e = RosArgs::parse(s(&["--ros-args", "-r", "nonsense"])).err().map(|e| e.to_string());
        assert!(e.unwrap_or_default().contains("nonsense"));
        assert!(RosArgs::parse(s(&["--ros-args", "-p"])).is_err());
        assert!(RosArgs::parse(s(&["--ros-args", "--bogus"])).is_err());
    }
}
