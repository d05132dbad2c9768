//! Advisory locks on the parts of an output directory, so that two processes
//! (job-array tasks with overlapping shards, a rerun started while the first one
//! still runs) never write into the same run or preparation.
//!
//! A claim is an exclusive `flock` on a small lock file (`std::fs::File::lock`),
//! held while the claim lives and released by the kernel when the process ends,
//! however it ends (SIGKILL included), so a lock is never stale. The file stays
//! (removing it could let two processes lock two different files of one name)
//! and holds who claimed it last, for the messages. Advisory locks work on local
//! file systems and on NFSv4; Lustre needs the `flock` mount option.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};

/// An exclusive claim on a lock file, released when dropped.
#[derive(Debug)]
pub struct Claim {
    file: File,
    path: PathBuf,
}

impl Claim {
    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for Claim {
    fn drop(&mut self) {
        let _ = self.file.unlock();
    }
}

fn open(path: &Path) -> std::io::Result<File> {
    if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
}

/// Who holds a claim: `pid P on HOST since UNIX-SECONDS`, as the holder wrote it.
pub fn holder(path: &Path) -> String {
    std::fs::read_to_string(path)
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "an unknown process".into())
}

fn stamp(file: &mut File) {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_else(|_| "?".into());
    let since = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    // Best effort: the lock itself is what matters, the text is for people.
    let _ = file.set_len(0);
    let _ = file.rewind();
    let _ = writeln!(file, "pid {} on {host} since {since}", std::process::id());
}

/// Claim `path` if nobody holds it; `None` if another process (or another
/// claim in this one) does.
pub fn try_claim(path: &Path) -> std::io::Result<Option<Claim>> {
    let mut file = open(path)?;
    match file.try_lock() {
        Ok(()) => {
            stamp(&mut file);
            Ok(Some(Claim {
                file,
                path: path.to_path_buf(),
            }))
        }
        Err(TryLockError::WouldBlock) => Ok(None),
        Err(TryLockError::Error(e)) => Err(e),
    }
}

/// Claim `path`, waiting for its holder to release it. `waiting(holder)` is
/// called once if it has to wait.
pub fn claim(path: &Path, waiting: &mut dyn FnMut(&str)) -> std::io::Result<Claim> {
    if let Some(c) = try_claim(path)? {
        return Ok(c);
    }
    waiting(&holder(path));
    let mut file = open(path)?;
    file.lock()?;
    stamp(&mut file);
    Ok(Claim {
        file,
        path: path.to_path_buf(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_claim_excludes_others_until_dropped() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("sub").join(".lock");
        let a = try_claim(&p).unwrap().expect("free");
        assert_eq!(a.path(), p.as_path());
        // A second open file description, as another process would have.
        assert!(try_claim(&p).unwrap().is_none());
        assert!(holder(&p).contains(&format!("pid {}", std::process::id())));
        drop(a);
        assert!(try_claim(&p).unwrap().is_some());
    }

    #[test]
    fn claim_waits_for_the_holder() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join(".lock");
        let a = try_claim(&p).unwrap().unwrap();
        let released = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let r2 = released.clone();
        let t = std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_millis(200));
            r2.store(true, std::sync::atomic::Ordering::SeqCst);
            drop(a);
        });
        let mut waited = None;
        let _b = claim(&p, &mut |h| waited = Some(h.to_string())).unwrap();
        // Only got it once the holder let go.
        assert!(released.load(std::sync::atomic::Ordering::SeqCst));
        assert!(waited.unwrap().contains("pid"));
        t.join().unwrap();
    }
}
