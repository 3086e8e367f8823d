//! Atomic output: write into a temporary file beside the target, then rename it into place, so a
//! failed or interrupted run never leaves a half-written file under the target name. Temporary
//! files being written are registered, so that an interrupt handler can remove them
//! ([`remove_unfinished`]); only a kill that allows no handler (SIGKILL, power loss) can leave one
//! behind, as a hidden `.hexsculpt-*.part` file, never under the target's name. The handler and
//! the rename into place take one lock, so no file is published once the handler has run.
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// The temporary files being written, the files published, and whether the run was interrupted.
struct Unfinished {
    files: Vec<PathBuf>,
    published: Vec<PathBuf>,
    interrupted: bool,
}

static UNFINISHED: Mutex<Unfinished> =
    Mutex::new(Unfinished { files: Vec::new(), published: Vec::new(), interrupted: false });

fn unfinished() -> MutexGuard<'static, Unfinished> {
    UNFINISHED.lock().unwrap_or_else(|e| e.into_inner())
}

fn unregister(p: &Path) {
    unfinished().files.retain(|q| q != p);
}

/// Remove the temporary files still being written, and publish none from now on (for an
/// interrupt handler). Returns the files published before, which stay.
pub fn remove_unfinished() -> Vec<PathBuf> {
    let mut list = unfinished();
    list.interrupted = true;
    for p in list.files.iter() {
        let _ = std::fs::remove_file(p);
    }
    list.published.clone()
}

/// A temporary file beside `path`, registered as unfinished. It is made and registered under the
/// handler's lock: an interrupt between the two would leave a file the handler does not know of
/// (the interrupt test caught one left after SIGTERM). None is made once the handler has run.
pub fn temp_beside(path: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut list = unfinished();
    if list.interrupted {
        return Err(std::io::Error::new(std::io::ErrorKind::Interrupted, "interrupted: not written"));
    }
    let tmp = tempfile::Builder::new().prefix(".hexsculpt-").suffix(".part").tempfile_in(dir)?;
    list.files.push(tmp.path().to_path_buf());
    Ok(tmp)
}

pub fn write_atomic<F>(path: &Path, fill: F) -> std::io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    let tmp = temp_beside(path)?;
    let result = (|| {
        let mut w = BufWriter::with_capacity(1 << 20, tmp.as_file());
        fill(&mut w)?;
        w.flush()?;
        tmp.as_file().sync_all()
    })();
    match result {
        Ok(()) => publish(tmp, path),
        Err(e) => {
            unregister(tmp.path());
            Err(e)
        }
    }
}

/// Give a finished temporary file the usual permissions (temporary files are private) and
/// rename it into place.
pub fn publish(tmp: tempfile::NamedTempFile, path: &Path) -> std::io::Result<()> {
    let mut list = unfinished();
    if list.interrupted {
        return Err(std::io::Error::new(std::io::ErrorKind::Interrupted, "interrupted: not written"));
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(tmp.path(), std::fs::Permissions::from_mode(0o644))?;
    }
    let name = tmp.path().to_path_buf();
    let done = tmp.persist(path).map_err(|e| e.error);
    list.files.retain(|q| *q != name);
    if done.is_ok() {
        list.published.push(path.to_path_buf());
    }
    done.map(|_| ())
}
