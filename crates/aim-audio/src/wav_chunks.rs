//! A WAV file read a chunk of frames at a time: one channel of a long recording in flat memory (the
//! stream processor of `aim process --stream` keeps only the periods it uses).
//!
//! hound parses the header (every encoding [`crate::wav::read_wav`] reads is read here); the data
//! are then read in blocks of bytes and converted in bulk, as `read_wav` does.
use crate::wav::AudioError;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// How one sample is stored.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Enc {
    U8,
    I16,
    I24in3,
    I24in4,
    I32,
    F32,
}

/// An open WAV file delivering one channel in chunks.
#[derive(Debug)]
pub struct WavChunks {
    reader: BufReader<File>,
    path: PathBuf,
    sample_rate: u32,
    channels: usize,
    channel: usize,
    width: usize,
    enc: Enc,
    scale: f64,
    frames: usize,
    left: usize,
    bytes: Vec<u8>,
}

fn err(path: &Path, what: impl std::fmt::Display) -> AudioError {
    AudioError(format!("{}: {what}", path.display()))
}

impl WavChunks {
    /// Opens `path` for channel `channel` (0-based). Errors as `read_wav`'s for a bad file.
    pub fn open(path: &Path, channel: usize) -> Result<Self, AudioError> {
        let f = File::open(path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => err(path, "no such file"),
            _ => err(path, e),
        })?;
        if f.metadata().map(|m| m.len()).unwrap_or(0) == 0 {
            return Err(err(path, "the file is empty"));
        }
        let r = hound::WavReader::new(BufReader::new(f))
            .map_err(|e| err(path, format!("not a valid WAV file ({e})")))?;
        let spec = r.spec();
        let nch = spec.channels as usize;
        if nch == 0 {
            return Err(err(path, "the WAV file declares no channels"));
        }
        if channel >= nch {
            return Err(err(
                path,
                format!("channel {channel} asked for, the file has {nch}"),
            ));
        }
        let declared = r.len() as usize;
        if declared == 0 {
            return Err(err(path, "the WAV file holds no samples"));
        }
        let mut reader = r.into_inner();
        // hound leaves the reader at the first data byte, just after the chunk's 4-byte length.
        let start = reader.stream_position().map_err(|e| err(path, e))?;
        let mut len = [0u8; 4];
        reader
            .seek(SeekFrom::Start(start - 4))
            .and_then(|_| reader.read_exact(&mut len))
            .map_err(|e| err(path, e))?;
        let data_len = u32::from_le_bytes(len) as usize;
        let width = data_len / declared;
        let total = reader.get_ref().metadata().map_err(|e| err(path, e))?.len();
        let avail = (total.saturating_sub(start) as usize) / width.max(1);
        if avail < declared {
            return Err(err(
                path,
                format!("the WAV file is truncated ({avail} of {declared} samples present)"),
            ));
        }
        let enc = match (spec.sample_format, width, spec.bits_per_sample) {
            (hound::SampleFormat::Int, 1, 8) => Enc::U8,
            (hound::SampleFormat::Int, 2, 16) => Enc::I16,
            (hound::SampleFormat::Int, 3, 24) => Enc::I24in3,
            (hound::SampleFormat::Int, 4, 24) => Enc::I24in4,
            (hound::SampleFormat::Int, 4, 32) => Enc::I32,
            (hound::SampleFormat::Float, 4, 32) => Enc::F32,
            (_, w, _) if w > 4 => return Err(err(path, "sample width not supported")),
            _ => return Err(err(path, "this WAV encoding is not supported")),
        };
        Ok(WavChunks {
            reader,
            path: path.to_path_buf(),
            sample_rate: spec.sample_rate,
            channels: nch,
            channel,
            width,
            enc,
            scale: 1.0 / (1u64 << (spec.bits_per_sample.clamp(1, 63) - 1)) as f64,
            frames: declared / nch,
            left: declared / nch,
            bytes: Vec::new(),
        })
    }

    /// Sample rate, Hz.
    pub fn sample_rate(&self) -> u32 {
        self.sample_rate
    }

    /// Frames in the file.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Channels in the file.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Replaces `out` by the next `max_frames` frames (fewer at the end; none once all are read)
    /// of the channel; returns how many.
    pub fn next_chunk(
        &mut self,
        max_frames: usize,
        out: &mut Vec<f64>,
    ) -> Result<usize, AudioError> {
        out.clear();
        let n = max_frames.min(self.left);
        if n == 0 {
            return Ok(0);
        }
        let frame = self.width * self.channels;
        self.bytes.resize(n * frame, 0);
        self.reader
            .read_exact(&mut self.bytes)
            .map_err(|e| err(&self.path, format!("the WAV file is truncated ({e})")))?;
        self.left -= n;
        let (w, off, s) = (self.width, self.channel * self.width, self.scale);
        let at = |fr: &[u8]| -> [u8; 4] {
            let mut b = [0u8; 4];
            b[..w].copy_from_slice(&fr[off..off + w]);
            b
        };
        let chunks = self.bytes.chunks_exact(frame);
        match self.enc {
            Enc::U8 => out.extend(chunks.map(|f| (f[off] as f64 - 128.0) * s)),
            Enc::I16 => {
                out.extend(chunks.map(|f| i16::from_le_bytes([f[off], f[off + 1]]) as f64 * s))
            }
            Enc::I24in3 | Enc::I24in4 => out.extend(chunks.map(|f| {
                let b = at(f);
                (i32::from_le_bytes([0, b[0], b[1], b[2]]) >> 8) as f64 * s
            })),
            Enc::I32 => out.extend(chunks.map(|f| i32::from_le_bytes(at(f)) as f64 * s)),
            Enc::F32 => out.extend(chunks.map(|f| f32::from_le_bytes(at(f)) as f64)),
        }
        if let Some(i) = out.iter().position(|v| !v.is_finite()) {
            let frame_no = self.frames - self.left - n + i;
            return Err(err(
                &self.path,
                format!("frame {frame_no} is not a finite number"),
            ));
        }
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wav::{read_wav, write_wav, SampleFormat, Wav};

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("aim-wav-chunks-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    #[test]
    fn chunks_equal_the_whole_read_for_every_format_and_channel() {
        let n = 10_007;
        let ch: Vec<Vec<f64>> = (0..3)
            .map(|c| {
                (0..n)
                    .map(|i| 0.9 * ((i as f64 * (0.01 + 0.003 * c as f64)).sin()))
                    .collect()
            })
            .collect();
        for fmt in [SampleFormat::Int16, SampleFormat::Float32] {
            for nch in [1, 2, 3] {
                let p = tmp(&format!("c{nch}-{fmt:?}.wav"));
                let wav = Wav {
                    sample_rate: 48_000,
                    channels: ch[..nch].to_vec(),
                };
                write_wav(&p, &wav, fmt).unwrap();
                let whole = read_wav(&p).unwrap();
                for c in 0..nch {
                    for block in [1, 999, 4800, n + 5] {
                        let mut r = WavChunks::open(&p, c).unwrap();
                        assert_eq!((r.frames(), r.sample_rate()), (n, 48_000));
                        let (mut got, mut buf) = (Vec::new(), Vec::new());
                        while r.next_chunk(block, &mut buf).unwrap() > 0 {
                            got.extend_from_slice(&buf);
                        }
                        assert_eq!(got, whole.channels[c], "{fmt:?} {nch} ch {c} block {block}");
                    }
                }
            }
        }
    }

    #[test]
    fn bad_files_are_one_clear_error() {
        let p = tmp("bad.wav");
        std::fs::write(&p, b"not a wav at all").unwrap();
        assert!(WavChunks::open(&p, 0).is_err());
        std::fs::write(&p, b"").unwrap();
        assert!(WavChunks::open(&p, 0).unwrap_err().0.contains("empty"));
        assert!(WavChunks::open(&tmp("none.wav"), 0)
            .unwrap_err()
            .0
            .contains("no such file"));
        let good = tmp("trunc.wav");
        let wav = Wav {
            sample_rate: 8000,
            channels: vec![vec![0.1; 1000]],
        };
        write_wav(&good, &wav, SampleFormat::Int16).unwrap();
        assert!(WavChunks::open(&good, 1).unwrap_err().0.contains("channel"));
        let bytes = std::fs::read(&good).unwrap();
        std::fs::write(&good, &bytes[..bytes.len() - 100]).unwrap();
        assert!(WavChunks::open(&good, 0)
            .unwrap_err()
            .0
            .contains("truncated"));
    }
}
