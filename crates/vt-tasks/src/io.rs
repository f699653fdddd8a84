//! Writing (and copying) files atomically: a reader never sees a half-written report or grasp.

use crate::{Result, TaskError};
use std::path::Path;

/// [`vt_nets::write_atomic`] (temporary file beside `path`, sync, rename) with the I/O error
/// as a [`TaskError::Io`] naming the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    vt_nets::write_atomic(path, bytes).map_err(|source| TaskError::Io {
        path: path.to_owned(),
        source,
    })
}

/// Copies `from` to `to` through [`write_atomic`], so a reader of `to` never sees half a copy;
/// either side's I/O error names its file.
pub fn copy_atomic(from: &Path, to: &Path) -> Result<()> {
    let bytes = std::fs::read(from).map_err(|source| TaskError::Io {
        path: from.to_owned(),
        source,
    })?;
    write_atomic(to, &bytes)
}

/// A training process's claim on its run directory: the file [`RunLock::FILE`] in it, created
/// exclusively and holding `pid <pid> host <host>`, removed when the lock is dropped.
///
/// Why: two trainers writing one run directory (a sweep started twice, or one `vt-magic train`
/// by hand beside a sweep) would interleave checkpoints and metrics. With the lock the second
/// stops with [`TaskError::Locked`] before writing anything, and `vt-magic sweep` leaves a
/// locked run to its holder.
///
/// A process killed with `kill -9` leaves its file behind. A lock whose holder is on this
/// machine and no longer alive (checked in `/proc`, a zombie counting as gone) is stale and
/// taken over, so a run killed that way resumes as before. A holder on another machine (a
/// shared file system) cannot be checked: its lock stands until the file is deleted by hand.
#[derive(Debug)]
pub struct RunLock {
    path: std::path::PathBuf,
}

impl RunLock {
    /// The lock's file name inside the run directory.
    pub const FILE: &'static str = ".train.lock";

    /// Takes the lock of `dir` (created if missing), or says who holds it.
    pub fn acquire(dir: &Path) -> Result<RunLock> {
        use std::io::Write;
        let path = dir.join(Self::FILE);
        let io = |source| TaskError::Io {
            path: path.clone(),
            source,
        };
        std::fs::create_dir_all(dir).map_err(|source| TaskError::Io {
            path: dir.to_owned(),
            source,
        })?;
        let me = format!("pid {} host {}", std::process::id(), host());
        // Twice: the second time after removing a stale lock.
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    let lock = RunLock { path: path.clone() };
                    f.write_all(me.as_bytes()).map_err(io)?;
                    return Ok(lock);
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    match Self::holder(dir) {
                        Some(holder) => return Err(TaskError::Locked { path, holder }),
                        None => {
                            let _ = std::fs::remove_file(&path);
                        }
                    }
                }
                Err(source) => return Err(io(source)),
            }
        }
        Err(TaskError::Locked {
            path,
            holder: "another process (it took the lock as this one cleared a stale one)".into(),
        })
    }

    /// Who holds the lock of `dir` (`pid <pid> host <host>`), or `None` when nobody does: no
    /// file, or a stale one (its holder is on this machine and gone, or the file is not a
    /// lock's).
    pub fn holder(dir: &Path) -> Option<String> {
        let text = std::fs::read_to_string(dir.join(Self::FILE)).ok()?;
        let text = text.trim().to_string();
        let mut words = text.split_whitespace();
        let (Some("pid"), Some(pid), Some("host"), Some(h)) =
            (words.next(), words.next(), words.next(), words.next())
        else {
            return None;
        };
        let pid: u32 = pid.parse().ok()?;
        let proc = Path::new("/proc");
        if h == host() && proc.join("self").exists() {
            // The state is the field after the command's closing parenthesis.
            let stat = std::fs::read_to_string(proc.join(pid.to_string()).join("stat")).ok()?;
            let state = stat.rsplit(')').next()?.split_whitespace().next()?;
            if state == "Z" || state == "X" {
                return None;
            }
        }
        Some(text)
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// This machine's name (`/proc/sys/kernel/hostname`, else `$HOSTNAME`), `unknown` without
/// either; spaces would break the lock's format, so none are kept.
fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|h| h.split_whitespace().collect::<String>())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_lock_is_exclusive_released_on_drop_and_taken_over_when_stale() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("run");
        let lock = RunLock::acquire(&dir).unwrap();
        let me = format!("pid {} host {}", std::process::id(), host());
        assert_eq!(RunLock::holder(&dir).as_deref(), Some(me.as_str()));
        match RunLock::acquire(&dir) {
            Err(TaskError::Locked { path, holder }) => {
                assert_eq!(path, dir.join(RunLock::FILE));
                assert_eq!(holder, me);
            }
            other => panic!("a held lock was taken again: {other:?}"),
        }
        drop(lock);
        assert!(!dir.join(RunLock::FILE).exists());
        assert_eq!(RunLock::holder(&dir), None);

        // A holder on this machine that has exited: stale, taken over.
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let gone = child.id();
        child.wait().unwrap();
        let file = dir.join(RunLock::FILE);
        std::fs::write(&file, format!("pid {gone} host {}", host())).unwrap();
        assert_eq!(RunLock::holder(&dir), None);
        let lock = RunLock::acquire(&dir).unwrap();
        assert_eq!(RunLock::holder(&dir).as_deref(), Some(me.as_str()));
        drop(lock);

        // A holder on another machine cannot be checked: it stands.
        std::fs::write(&file, format!("pid {gone} host elsewhere-{}", host())).unwrap();
        assert!(matches!(
            RunLock::acquire(&dir),
            Err(TaskError::Locked { .. })
        ));
        // Not a lock's text: stale.
        std::fs::write(&file, "").unwrap();
        assert!(RunLock::acquire(&dir).is_ok());
    }
}
