//! Where message definitions come from: Tendon's generated types first, then `.msg`/`.srv` files
//! of installed ROS packages (`<prefix>/share` of every `AMENT_PREFIX_PATH` entry, then the repo
//! venv's `.venv/share`), then tendon_bag's builtins.

use std::path::{Path, PathBuf};

use tendon_bag::{BuiltinSource, ChainSource, DefinitionSource, DirSource, MapSource};

/// Owns the sources; [`Definitions::source`] chains them.
#[derive(Debug, Clone)]
pub struct Definitions {
    generated: MapSource,
    installed: DirSource,
}

/// Share directories searched for `.msg` files, in order.
pub fn share_roots() -> Vec<PathBuf> {
    let mut roots = Vec::new();
    if let Some(p) = std::env::var_os("AMENT_PREFIX_PATH") {
        roots.extend(std::env::split_paths(&p).filter(|p| !p.as_os_str().is_empty()).map(|p| p.join("share")));
    }
    if let Some(v) = std::env::var_os("VIRTUAL_ENV") {
        roots.push(Path::new(&v).join("share"));
    }
    // The repo venv (scripts/setup-venv.sh), found from the binary's location in target/<profile>/.
    if let Ok(exe) = std::env::current_exe() {
        for dir in exe.ancestors().skip(1).take(5) {
            let share = dir.join(".venv").join("share");
            if share.is_dir() {
                roots.push(share);
                break;
            }
        }
    }
    roots.dedup();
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
