//! Where message definitions come from: Tendon's generated types first, then `.msg`/`.srv` files
//! of installed ROS packages ([`share_roots`]), then tendon_bag's builtins. The CLI tools use the same.

use std::path::{Path, PathBuf};

use tendon_bag::{BuiltinSource, ChainSource, DefinitionSource, DirSource, MapSource};

/// Owns the sources; [`Definitions::source`] chains them.
#[derive(Debug, Clone)]
pub struct Definitions {
    generated: MapSource,
    installed: DirSource,
}

/// Share directories searched for `.msg` files, in order: `TENDON_MSG_PATH` share dirs, `<prefix>/share` of
/// every `AMENT_PREFIX_PATH` entry, the active venv, then the repo venv's `.venv/share` found above the
/// binary (target/<profile>/) or above the current directory. One list for the recorder and the CLI tools,
/// so `bag record` and `topic echo` resolve a type the same way.
pub fn share_roots() -> Vec<PathBuf> {
    let mut roots = Vec::new();
    let split = |v: &std::ffi::OsStr| std::env::split_paths(v).filter(|p| !p.as_os_str().is_empty()).collect::<Vec<_>>();
    if let Some(v) = std::env::var_os("TENDON_MSG_PATH") {
        roots.extend(split(&v));
    }
    if let Some(p) = std::env::var_os("AMENT_PREFIX_PATH") {
        roots.extend(split(&p).into_iter().map(|p| p.join("share")));
    }
    if let Some(v) = std::env::var_os("VIRTUAL_ENV") {
        roots.push(Path::new(&v).join("share"));
    }
    let venv_above =
        |start: &Path, levels: usize| start.ancestors().take(levels).map(|d| d.join(".venv").join("share")).find(|s| s.is_dir());
    if let Some(share) = std::env::current_exe().ok().and_then(|exe| venv_above(exe.parent()?, 5)) {
        roots.push(share);
    }
    if let Some(share) = std::env::current_dir().ok().and_then(|d| venv_above(&d, usize::MAX)) {
        roots.push(share);
    }
    let mut seen = std::collections::BTreeSet::new();
    roots.retain(|r| seen.insert(r.clone()));
    roots
}

impl Definitions {
    /// Generated types plus the installed packages under [`share_roots`].
    pub fn discover() -> Self {
        Self::with_roots(share_roots())
    }
    pub fn with_roots(roots: Vec<PathBuf>) -> Self {
        let mut generated = MapSource::new();
        for (name, text) in tendon_msgs::all_definitions() {
            generated.insert(name, text);
        }
        Self { generated, installed: DirSource::new(roots) }
    }
    pub fn roots(&self) -> &[PathBuf] {
        &self.installed.roots
    }
    /// The chain: generated, installed, builtin.
    pub fn source(&self) -> ChainSource<'_> {
        ChainSource::new(vec![&self.generated, &self.installed, &BuiltinSource])
    }
    /// Whether `type_name`'s own definition is known (dependencies are checked when a schema is
    /// built).
    pub fn knows(&self, type_name: &str) -> bool {
        self.source().definition(type_name).is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generated_types_have_full_schemas() {
        let d = Definitions::with_roots(vec![]);
        let s = tendon_bag::schema_text("tendon_msgs/msg/SeaState", &d.source());
        assert!(s.is_ok_and(|s| s.contains("MSG: std_msgs/Header") && s.contains("MSG: builtin_interfaces/Time")));
        assert!(!d.knows("nope_msgs/msg/Nope"));
    }
}
