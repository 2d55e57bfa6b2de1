use super::*;

fn temps(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with(".tmp"))
        .collect()
}

/// A folder holding `s.json` with the text `old`, and that file's path.
fn old_target() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("s.json");
    std::fs::write(&target, b"old").unwrap();
    (dir, target)
}

#[test]
fn commit_replaces_the_target_whole() {
    let (dir, target) = old_target();
    let out = OutputFile::reserve(&target).unwrap();
    assert_eq!(temps(dir.path()).len(), 1);
    assert_eq!(std::fs::read(&target).unwrap(), b"old");
    out.commit(b"new").unwrap();
    assert_eq!(std::fs::read(&target).unwrap(), b"new");
    assert!(temps(dir.path()).is_empty());
}

#[test]
fn dropping_keeps_the_previous_file_and_removes_the_temp() {
    let (dir, target) = old_target();
    {
        let out = OutputFile::reserve(&target).unwrap();
        std::fs::write(out.writing_path(), b"partial").unwrap();
    }
    assert_eq!(std::fs::read(&target).unwrap(), b"old");
    assert!(temps(dir.path()).is_empty());
    let out = OutputFile::reserve(dir.path().join("new.json")).unwrap();
    out.discard();
    assert!(!dir.path().join("new.json").exists());
    assert!(temps(dir.path()).is_empty());
}

#[test]
fn reserve_fails_in_a_missing_folder() {
    let dir = tempfile::tempdir().unwrap();
    assert!(OutputFile::reserve(dir.path().join("no/s.json")).is_err());
    assert!(OutputFile::reserve(dir.path()).is_err(), "a folder");
    assert!(temps(dir.path()).is_empty());
}

#[cfg(unix)]
#[test]
fn special_targets_are_written_in_place() {
    assert!(is_special(Path::new("/dev/null")));
    let out = OutputFile::reserve("/dev/null").unwrap();
    assert_eq!(out.writing_path(), Path::new("/dev/null"));
    out.commit(b"x").unwrap();
    assert!(Path::new("/dev/null").exists());
    let full = OutputFile::reserve("/dev/full").unwrap();
    assert!(full.commit(b"x").is_err());
}

#[cfg(unix)]
#[test]
fn a_symbolic_link_keeps_pointing_at_the_new_file() {
    let dir = tempfile::tempdir().unwrap();
    let real = dir.path().join("real.json");
    std::fs::write(&real, b"old").unwrap();
    let link = dir.path().join("link.json");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    OutputFile::reserve(&link).unwrap().commit(b"new").unwrap();
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read(&real).unwrap(), b"new");
}
