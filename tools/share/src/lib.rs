//! Where Tendon's binaries find their data (launch configs, gap models, sweep tables, the rclpy
//! examples, `.msg` files): one lookup, the same for every binary, instead of paths compiled in
//! with `CARGO_MANIFEST_DIR` (which break as soon as the binary leaves the checkout).
//!
//! Lookup order ([`Share::locate`]):
//! 1. `TENDON_SHARE`: a share folder (install layout, `PREFIX/share/tendon`; a source tree is
//!    accepted too). Set but unusable is an error, not a fall-through: the user asked for it.
//! 2. `<exe dir>/../share/tendon`: the install layout of `scripts/install.sh PREFIX`
//!    (`PREFIX/bin/<exe>`).
//! 3. The source tree holding the executable (`<root>/target/release/<exe>`, any depth): the first
//!    ancestor of the executable's folder with `launch-configs/` and `sim-plant/models/`.
//!
//! The two layouts differ only in where each [`Data`] lives ([`Data::install_path`],
//! [`Data::source_path`]); [`Share::resolve`] maps a source-tree path such as
//! `sim-plant/models/sea_bench.yaml` (what launch configs and docs name) to either layout.
//!
//! Pure: std only, no DDS; the environment and `current_exe` are read only in [`Share::locate`].

use std::ffi::OsString;
use std::fmt;
use std::path::{Component, Path, PathBuf};

/// A kind of data a binary may need.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Data {
    /// Launch files (`*.yaml` for `tendon launch` and `tendon experiment`).
    LaunchConfigs,
    /// Gap models (`sea_bench.yaml`, ...; `tendon gap`, plant_simulator `model_file`).
    Models,
    /// Sweep tables (`sweep_table.json` of `quadruped_sweep`; the stiffness scheduler ships one compiled in).
    SweepTables,
    /// Example scripts (`rclpy/*.py`, which some experiments run).
    Examples,
    /// The `tendon_msgs` `.msg` files (install: the ament layout `share/tendon_msgs/msg`).
    Msgs,
}

impl Data {
    pub const ALL: [Data; 5] = [Data::LaunchConfigs, Data::Models, Data::SweepTables, Data::Examples, Data::Msgs];

    /// Relative to `PREFIX/share/tendon`.
    pub fn install_path(self) -> &'static str {
        match self {
            Data::LaunchConfigs => "launch-configs",
            Data::Models => "models",
            Data::SweepTables => "sweep-tables",
            Data::Examples => "examples",
            Data::Msgs => "../tendon_msgs/msg",
        }
    }

    /// Relative to the source tree's root.
    pub fn source_path(self) -> &'static str {
        match self {
            Data::LaunchConfigs => "launch-configs",
            Data::Models => "sim-plant/models",
            Data::SweepTables => "laws/stiffness-schedule/data",
            Data::Examples => "examples",
            Data::Msgs => "msgs/msg",
        }
    }
}

/// Which layout a share root has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// `PREFIX/share/tendon` as `scripts/install.sh` writes it.
    Install,
    /// A checkout of the repository.
    Source,
}

/// Why the share folder was taken from where it was.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    Env,
    BesideExecutable,
    SourceTree,
}

/// No share folder, or `TENDON_SHARE` names an unusable one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ShareError {
    /// `TENDON_SHARE` is set to a folder that has neither layout.
    BadEnv { path: PathBuf },
    /// Nothing found; the places looked at, in order.
    NotFound { tried: Vec<PathBuf> },
}

impl fmt::Display for ShareError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ShareError::BadEnv { path } => write!(
                f,
                "TENDON_SHARE={} is not a Tendon share folder (no launch-configs/ with models/ or sim-plant/models/)",
                path.display()
            ),
            ShareError::NotFound { tried } => {
                let t: Vec<String> = tried.iter().map(|p| p.display().to_string()).collect();
                write!(
                    f,
                    "no Tendon share folder (looked in {}); set TENDON_SHARE=PREFIX/share/tendon or install with scripts/install.sh PREFIX",
                    if t.is_empty() { "nothing: the executable's path is unknown".to_string() } else { t.join(", ") }
                )
            }
        }
    }
}

impl std::error::Error for ShareError {}

/// A located share root.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Share {
    root: PathBuf,
    layout: Layout,
    origin: Origin,
}

/// The layout of `dir`, if it has one.
fn layout_of(dir: &Path) -> Option<Layout> {
    if !dir.join(Data::LaunchConfigs.install_path()).is_dir() {
        return None;
    }
    if dir.join(Data::Models.install_path()).is_dir() {
        Some(Layout::Install)
    } else if dir.join(Data::Models.source_path()).is_dir() {
        Some(Layout::Source)
    } else {
        None
    }
}

impl Share {
    /// The share folder of this process: `TENDON_SHARE`, else beside the executable, else its
    /// source tree (module docs).
    pub fn locate() -> Result<Share, ShareError> {
        let exe = std::env::current_exe().ok();
        Share::locate_from(std::env::var_os("TENDON_SHARE"), exe.as_deref())
    }

    /// [`Share::locate`] with the environment value and executable path given.
    pub fn locate_from(env: Option<OsString>, exe: Option<&Path>) -> Result<Share, ShareError> {
        if let Some(v) = env.filter(|v| !v.is_empty()) {
            let root = PathBuf::from(v);
            return match layout_of(&root) {
                Some(layout) => Ok(Share { root, layout, origin: Origin::Env }),
                None => Err(ShareError::BadEnv { path: root }),
            };
        }
        let mut tried = Vec::new();
        if let Some(dir) = exe.and_then(Path::parent) {
            let installed = dir.join("../share/tendon");
            if layout_of(&installed) == Some(Layout::Install) {
                return Ok(Share { root: normalize(&installed), layout: Layout::Install, origin: Origin::BesideExecutable });
            }
            tried.push(installed);
            for a in dir.ancestors() {
                if layout_of(a) == Some(Layout::Source) {
                    return Ok(Share { root: a.to_path_buf(), layout: Layout::Source, origin: Origin::SourceTree });
                }
            }
            tried.push(dir.to_path_buf());
        }
        Err(ShareError::NotFound { tried })
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    pub fn layout(&self) -> Layout {
        self.layout
    }

    pub fn origin(&self) -> Origin {
        self.origin
    }

    /// The folder holding `data`.
    pub fn dir(&self, data: Data) -> PathBuf {
        let rel = match self.layout {
            Layout::Install => data.install_path(),
            Layout::Source => data.source_path(),
        };
        normalize(&self.root.join(rel))
    }

    /// A path relative to the source tree's root (`sim-plant/models/x.yaml`, `launch-configs/y.yaml`)
    /// in this share: the same path in a source tree; in an install, under the folder its [`Data`]
    /// is installed to (a path of no known data stays relative to the share root).
    pub fn resolve(&self, source_relative: &Path) -> PathBuf {
        if self.layout == Layout::Install {
            for d in Data::ALL {
                if let Ok(rest) = source_relative.strip_prefix(d.source_path()) {
                    return self.dir(d).join(rest);
                }
            }
        }
        self.root.join(source_relative)
    }
}

/// The folder holding `data` for this process ([`Share::locate`]).
pub fn dir(data: Data) -> Result<PathBuf, ShareError> {
    Ok(Share::locate()?.dir(data))
}

/// `a/b/../c` → `a/c` without touching the file system (so error messages show clean paths).
fn normalize(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.components().next_back(), Some(Component::Normal(_))) => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn mkdirs(root: &Path, dirs: &[&str]) {
        for d in dirs {
            std::fs::create_dir_all(root.join(d)).unwrap();
        }
    }

    /// A fake install prefix and a fake checkout with a `target/release` binary.
    fn trees() -> (tempfile::TempDir, PathBuf, PathBuf) {
        let t = tempfile::tempdir().unwrap();
        let prefix = t.path().join("prefix");
        mkdirs(&prefix, &["bin", "share/tendon/launch-configs", "share/tendon/models", "share/tendon_msgs/msg"]);
        let src = t.path().join("src");
        mkdirs(&src, &["launch-configs", "sim-plant/models", "target/release/deps"]);
        (t, prefix, src)
    }

    #[test]
    fn install_layout_beside_the_executable_comes_before_the_source_tree() {
        let (_t, prefix, _) = trees();
        let s = Share::locate_from(None, Some(&prefix.join("bin/tendon"))).unwrap();
        assert_eq!((s.layout(), s.origin()), (Layout::Install, Origin::BesideExecutable));
        assert_eq!(s.root(), prefix.join("share/tendon"));
        assert_eq!(s.dir(Data::Models), prefix.join("share/tendon/models"));
        assert_eq!(s.dir(Data::Msgs), prefix.join("share/tendon_msgs/msg"));
        assert_eq!(s.resolve(Path::new("sim-plant/models/sea_bench.yaml")), prefix.join("share/tendon/models/sea_bench.yaml"));
        assert_eq!(s.resolve(Path::new("launch-configs/default.yaml")), prefix.join("share/tendon/launch-configs/default.yaml"));
    }

    #[test]
    fn source_tree_is_found_from_target_release_and_deps() {
        let (_t, _, src) = trees();
        for exe in ["target/release/tendon", "target/release/deps/install-0123abcd"] {
            let s = Share::locate_from(None, Some(&src.join(exe))).unwrap();
            assert_eq!((s.layout(), s.origin(), s.root()), (Layout::Source, Origin::SourceTree, src.as_path()), "{exe}");
        }
        let s = Share::locate_from(None, Some(&src.join("target/release/tendon"))).unwrap();
        assert_eq!(s.dir(Data::Models), src.join("sim-plant/models"));
        assert_eq!(s.resolve(Path::new("sim-plant/models/sea_bench.yaml")), src.join("sim-plant/models/sea_bench.yaml"));
    }

    #[test]
    fn tendon_share_wins_and_a_bad_one_is_an_error() {
        let (_t, prefix, src) = trees();
        let share = prefix.join("share/tendon");
        let s = Share::locate_from(Some(share.clone().into_os_string()), Some(&src.join("target/release/tendon"))).unwrap();
        assert_eq!((s.origin(), s.root()), (Origin::Env, share.as_path()));
        let s = Share::locate_from(Some(src.clone().into_os_string()), None).unwrap();
        assert_eq!((s.layout(), s.origin()), (Layout::Source, Origin::Env));
        let bad = Share::locate_from(Some(prefix.join("bin").into_os_string()), Some(&src.join("target/release/tendon")));
        assert_eq!(bad, Err(ShareError::BadEnv { path: prefix.join("bin") }));
        // Empty = unset.
        let s = Share::locate_from(Some(OsString::new()), Some(&src.join("target/release/tendon"))).unwrap();
        assert_eq!(s.origin(), Origin::SourceTree);
    }

    #[test]
    fn nothing_found_names_where_it_looked() {
        let t = tempfile::tempdir().unwrap();
        mkdirs(t.path(), &["bin"]);
        let err = Share::locate_from(None, Some(&t.path().join("bin/tendon"))).unwrap_err();
        let text = err.to_string();
        assert!(text.contains("share/tendon") && text.contains("TENDON_SHARE"), "{text}");
        assert!(matches!(err, ShareError::NotFound { tried } if tried.len() == 2));
    }

    #[test]
    fn normalize_drops_dot_and_dot_dot() {
        assert_eq!(normalize(Path::new("/a/bin/../share/./tendon")), PathBuf::from("/a/share/tendon"));
        assert_eq!(normalize(Path::new("../x")), PathBuf::from("../x"));
    }
}
