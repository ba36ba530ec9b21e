//! Where the MGF reader gets the files it reads: the main file and those its `i` entities
//! include. The parser asks a [`Loader`] for bytes and does no I/O itself, so a scene can come
//! from memory (tests, text sent by a client) as well as from the file system ([`FsLoader`],
//! what the public entry points use).

use std::io;
use std::path::Path;

/// A source of MGF file contents.
pub trait Loader {
    /// The whole contents of the file at `path` (include paths are the including file's
    /// folder joined with the name the `i` entity gives).
    fn read(&mut self, path: &Path) -> io::Result<Vec<u8>>;

    /// `false` when `path` is known not to be a regular file of at most `max_bytes` bytes:
    /// the include is then refused before it is read. The default knows nothing and says
    /// `true`.
    fn is_regular(&self, path: &Path, max_bytes: u64) -> bool {
        let _ = (path, max_bytes);
        true
    }
}

/// Reads files from the file system.
#[derive(Clone, Copy, Debug, Default)]
pub struct FsLoader;

impl Loader for FsLoader {
    fn read(&mut self, path: &Path) -> io::Result<Vec<u8>> {
        std::fs::read(path)
    }

    fn is_regular(&self, path: &Path, max_bytes: u64) -> bool {
        // A file whose metadata cannot be read is left to `read`, which says why.
        std::fs::metadata(path).map_or(true, |m| m.is_file() && m.len() <= max_bytes)
    }
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;
    use std::io;
    use std::path::{Path, PathBuf};

    use super::Loader;
    use crate::mgf::{load_from, Options};
    use crate::model::ObjectKind;

    /// Files held in memory; every read is recorded.
    #[derive(Default)]
    struct Memory {
        files: HashMap<PathBuf, String>,
        reads: Vec<PathBuf>,
    }

    impl Loader for Memory {
        fn read(&mut self, path: &Path) -> io::Result<Vec<u8>> {
            self.reads.push(path.to_path_buf());
            self.files
                .get(path)
                .map(|t| t.clone().into_bytes())
                .ok_or_else(|| io::Error::new(io::ErrorKind::NotFound, "not in memory"))
        }
    }

    const SQUARE: &str = "v a =\n p 0 0 0\nv b =\n p 1 0 0\nv c =\n p 1 1 0\nv d =\n p 0 1 0\n";

    #[test]
    fn an_in_memory_loader_serves_the_main_file_and_its_includes() {
        let mut mem = Memory::default();
        mem.files.insert(
            PathBuf::from("mem/main.mgf"),
            format!("{SQUARE}i parts/square.mgf\ni parts/square.mgf -t 0 0 2\n"),
        );
        mem.files.insert(
            PathBuf::from("mem/parts/square.mgf"),
            "o square\nf a b c d\no\n".to_string(),
        );
        let (scene, stats) =
            load_from(&mut mem, Path::new("mem/main.mgf"), &Options::default()).expect("loads");
        // The include is read once, run twice.
        assert_eq!(
            mem.reads,
            [
                PathBuf::from("mem/main.mgf"),
                PathBuf::from("mem/parts/square.mgf")
            ]
        );
        assert_eq!(stats.files, 3);
        assert_eq!(stats.polygons, 2);
        let groups = scene
            .objects()
            .filter(|(_, o)| matches!(o.kind, ObjectKind::Group) && o.name.starts_with("square"))
            .count();
        assert_eq!(groups, 2);
        assert_eq!(scene.source.as_deref(), Some(Path::new("mem/main.mgf")));
    }

    #[test]
    fn a_missing_include_is_an_error_at_the_include() {
        let mut mem = Memory::default();
        mem.files.insert(
            PathBuf::from("m.mgf"),
            "# a comment\ni gone.mgf\n".to_string(),
        );
        let e = load_from(&mut mem, Path::new("m.mgf"), &Options::default()).unwrap_err();
        let at = e.location.expect("a location");
        assert_eq!((at.line, at.column), (2, 3));
        assert!(
            e.message.contains("cannot open gone.mgf: not in memory"),
            "{}",
            e.message
        );
    }
}
