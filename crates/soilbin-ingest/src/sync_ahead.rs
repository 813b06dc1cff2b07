//! Durable writes that do not wait for the disk at the end: [`SyncAhead`], the writer under
//! soilbin's atomic outputs (soilbin-workflow's `write_atomic`) and the catalog's Parquet parts.

use std::fs::File;
use std::io::{BufWriter, Write};

/// A buffered writer of a file that, each time `every` more bytes have reached the file,
/// starts `sync_data` of what is there on a thread of its own (one at a time), so that the
/// data goes to disk while the writer goes on, and the final `sync_all` waits for what came
/// after the last sync only. [`SyncAhead::finish`] flushes, syncs the whole file (beside the
/// sync in flight, not after it) and then waits for that one; its error, like any write's,
/// fails the write.
#[derive(Debug)]
pub struct SyncAhead<'f> {
    out: BufWriter<&'f File>,
    file: &'f File,
    every: usize,
    /// Bytes given since the last sync started.
    since: usize,
    pending: Option<std::thread::JoinHandle<std::io::Result<()>>>,
    /// Syncs started.
    started: usize,
}

impl<'f> SyncAhead<'f> {
    /// A writer of `file` (at its current position) syncing ahead every `every` bytes.
    pub fn new(file: &'f File, every: usize) -> SyncAhead<'f> {
        SyncAhead {
            out: BufWriter::new(file),
            file,
            every,
            since: 0,
            pending: None,
            started: 0,
        }
    }

    /// Syncs ahead started so far.
    pub fn started(&self) -> usize {
        self.started
    }

    /// The sync in flight waited for; its error returned.
    fn wait(&mut self) -> std::io::Result<()> {
        match self.pending.take() {
            Some(h) => h
                .join()
                .unwrap_or_else(|_| Err(std::io::Error::other("a sync ahead panicked"))),
            None => Ok(()),
        }
    }

    /// Everything written flushed and the whole file synced (`sync_all`).
    pub fn finish(self) -> std::io::Result<()> {
        let file = self.file;
        self.written()?.sync(file)
    }

    /// Everything written flushed, the file not yet synced: for a caller that syncs several
    /// files together, off the threads that computed them ([`Unsynced::sync`]).
    pub fn written(mut self) -> std::io::Result<Unsynced> {
        self.out.flush()?;
        Ok(Unsynced {
            pending: self.pending.take(),
        })
    }
}

/// A [`SyncAhead`]'s file written but not yet durable: the sync ahead still in flight, if any.
#[derive(Debug)]
#[must_use = "the file is not durable until it is synced"]
pub struct Unsynced {
    pending: Option<std::thread::JoinHandle<std::io::Result<()>>>,
}

impl Unsynced {
    /// The whole file synced (`sync_all`, beside the sync in flight, not after it), then that
    /// one waited for; the first error.
    pub fn sync(self, file: &File) -> std::io::Result<()> {
        let all = file.sync_all();
        let ahead = match self.pending {
            Some(h) => h
                .join()
                .unwrap_or_else(|_| Err(std::io::Error::other("a sync ahead panicked"))),
            None => Ok(()),
        };
        all.and(ahead)
    }
}

impl Write for SyncAhead<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        // The sync ahead starts before the bytes are taken, so that an error here has taken
        // none (`Write`'s contract). A thread that cannot be made only means no sync ahead: the
        // final sync makes the file durable all the same.
        if self.since >= self.every && self.pending.as_ref().is_none_or(|h| h.is_finished()) {
            self.wait()?;
            self.out.flush()?;
            let file = self.file.try_clone()?;
            if let Ok(h) = std::thread::Builder::new()
                .name("sync-ahead".into())
                .spawn(move || file.sync_data())
            {
                self.pending = Some(h);
                self.started += 1;
            }
            self.since = 0;
        }
        let n = self.out.write(buf)?;
        self.since += n;
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn syncs_ahead_every_so_many_bytes_and_writes_every_byte() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("long.csv");
        let file = File::create(&path).unwrap();
        let bytes: Vec<u8> = (0..8 * 65_536u32).map(|i| (i % 251) as u8).collect();
        let mut w = SyncAhead::new(&file, 65_536);
        for piece in bytes.chunks(65_536) {
            w.write_all(piece).unwrap();
            // A sync in flight skips the next start; waiting makes every crossing start one,
            // at the write after it (the last crossing has none).
            w.wait().unwrap();
        }
        assert_eq!(w.started(), 7);
        w.finish().unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), bytes);
        // A short output is only synced once, by its sync_all at the end.
        let mut w = SyncAhead::new(&file, 1 << 20);
        w.write_all(&bytes[..1000]).unwrap();
        assert_eq!(w.started(), 0);
    }
}
