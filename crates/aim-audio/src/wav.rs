//! WAV files: read 16/24/32-bit integer or 32-bit float, any channel count and rate; write 16-bit or float.
//!
//! Every failure is an [`AudioError`] with one line a user can act on; nothing here panics.
use std::fmt;
use std::path::Path;

/// A decoded recording: samples as f64 in [-1, 1], one Vec per channel.
#[derive(Debug, Clone, PartialEq)]
pub struct Wav {
    /// Sample rate, Hz.
    pub sample_rate: u32,
    /// De-interleaved channels, each the same length.
    pub channels: Vec<Vec<f64>>,
}

impl Wav {
    /// Frames per channel.
    pub fn frames(&self) -> usize {
        self.channels.first().map_or(0, |c| c.len())
    }

    /// One channel by index, with a clear error when it does not exist.
    pub fn channel(&self, i: usize) -> Result<&[f64], AudioError> {
        self.channels.get(i).map(|c| c.as_slice()).ok_or_else(|| {
            AudioError(format!(
                "channel {i} does not exist (the file has {})",
                self.channels.len()
            ))
        })
    }
}

/// How samples are stored when writing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleFormat {
    /// 16-bit signed integers (quantised, clipped at full scale).
    Int16,
    /// 32-bit IEEE floats (no quantisation).
    Float32,
}

/// An audio error with a one-line message.
#[derive(Debug, Clone, PartialEq)]
pub struct AudioError(pub String);

impl fmt::Display for AudioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for AudioError {}

fn describe(path: &Path, e: hound::Error) -> AudioError {
    let p = path.display();
    AudioError(match e {
        hound::Error::IoError(io) if io.kind() == std::io::ErrorKind::NotFound => {
            format!("{p}: no such file")
        }
        hound::Error::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            format!("{p}: the WAV file is truncated")
        }
        hound::Error::IoError(io) if io.to_string().contains("enough bytes") => {
            format!("{p}: the WAV file is truncated")
        }
        hound::Error::IoError(io) => format!("{p}: {io}"),
        hound::Error::FormatError(m) => format!("{p}: not a valid WAV file ({m})"),
        hound::Error::TooWide => format!("{p}: sample width not supported"),
        hound::Error::UnfinishedSample => format!("{p}: the WAV file is truncated mid-sample"),
        hound::Error::Unsupported => format!("{p}: this WAV encoding is not supported"),
        hound::Error::InvalidSampleFormat => format!("{p}: invalid sample format"),
    })
}

/// Reads a whole WAV file. Empty, truncated, non-WAV and non-finite files are errors.
///
/// The file is read in one go and its data chunk converted in bulk (hound parses the header, so
/// every encoding hound reads is read, WAVE_FORMAT_EXTENSIBLE included).
pub fn read_wav(path: &Path) -> Result<Wav, AudioError> {
    let bytes = std::fs::read(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => AudioError(format!("{}: no such file", path.display())),
        _ => AudioError(format!("{}: {e}", path.display())),
    })?;
    read_wav_bytes(&bytes, path)
}

/// Decodes a WAV file held in memory; `path` only names it in errors.
pub fn read_wav_bytes(bytes: &[u8], path: &Path) -> Result<Wav, AudioError> {
    if bytes.is_empty() {
        return Err(AudioError(format!("{}: the file is empty", path.display())));
    }
    let reader =
        hound::WavReader::new(std::io::Cursor::new(bytes)).map_err(|e| describe(path, e))?;
    let spec = reader.spec();
    let nch = spec.channels as usize;
    if nch == 0 {
        return Err(AudioError(format!(
            "{}: the WAV file declares no channels",
            path.display()
        )));
    }
    let declared = reader.len() as usize; // samples over all channels, from the header
    let cursor = reader.into_inner();
    // hound leaves the cursor at the first byte of the data chunk, just after its 4-byte length.
    let start = cursor.position() as usize;
    let data_len = bytes
        .get(start.saturating_sub(4)..start)
        .map_or(0, |b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
    if declared == 0 {
        return Err(AudioError(format!(
            "{}: the WAV file holds no samples",
            path.display()
        )));
    }
    let width = data_len / declared; // bytes per sample (hound checked the chunk divides evenly)
    let avail = bytes.len().saturating_sub(start) / width.max(1);
    if avail < declared {
        return Err(AudioError(format!(
            "{}: the WAV file is truncated ({} of {} samples present)",
            path.display(),
            avail,
            declared
        )));
    }
    let data = &bytes[start..start + declared * width];
    let scale = 1.0 / (1u64 << (spec.bits_per_sample.clamp(1, 63) - 1)) as f64;
    let channels = match (spec.sample_format, width, spec.bits_per_sample) {
        (hound::SampleFormat::Int, 1, 8) => {
            deinterleave::<1>(data, nch, |b| (b[0] as f64 - 128.0) * scale)
        }
        (hound::SampleFormat::Int, 2, 16) => {
            deinterleave::<2>(data, nch, |b| i16::from_le_bytes(b) as f64 * scale)
        }
        (hound::SampleFormat::Int, 3, 24) => deinterleave::<3>(data, nch, |b| {
            (i32::from_le_bytes([0, b[0], b[1], b[2]]) >> 8) as f64 * scale
        }),
        (hound::SampleFormat::Int, 4, 24) => deinterleave::<4>(data, nch, |b| {
            (i32::from_le_bytes([0, b[0], b[1], b[2]]) >> 8) as f64 * scale
        }),
        (hound::SampleFormat::Int, 4, 32) => {
            deinterleave::<4>(data, nch, |b| i32::from_le_bytes(b) as f64 * scale)
        }
        (hound::SampleFormat::Float, 4, 32) => {
            let ch = deinterleave::<4>(data, nch, |b| f32::from_le_bytes(b) as f64);
            check_finite(&ch, path)?;
            ch
        }
        (_, w, _) if w > 4 => return Err(describe(path, hound::Error::TooWide)),
        _ => return Err(describe(path, hound::Error::Unsupported)),
    };
    Ok(Wav {
        sample_rate: spec.sample_rate,
        channels,
    })
}

/// Splits interleaved `B`-byte samples into `nch` channels, converting each with `f`: one pass per
/// channel over the bytes, a loop the compiler unrolls (no per-sample reader calls).
fn deinterleave<const B: usize>(
    data: &[u8],
    nch: usize,
    f: impl Fn([u8; B]) -> f64,
) -> Vec<Vec<f64>> {
    let frame = B * nch;
    (0..nch)
        .map(|c| {
            data.chunks_exact(frame)
                .map(|fr| {
                    let mut b = [0u8; B];
                    b.copy_from_slice(&fr[c * B..(c + 1) * B]);
                    f(b)
                })
                .collect()
        })
        .collect()
}

/// The first non-finite sample (in file order) as an error.
fn check_finite(channels: &[Vec<f64>], path: &Path) -> Result<(), AudioError> {
    let nch = channels.len();
    let first = channels
        .iter()
        .enumerate()
        .filter_map(|(c, ch)| ch.iter().position(|v| !v.is_finite()).map(|f| f * nch + c))
        .min();
    match first {
        Some(i) => Err(AudioError(format!(
            "{}: sample {} (frame {}) is not a finite number",
            path.display(),
            i,
            i / nch
        ))),
        None => Ok(()),
    }
}

/// Writes channels (all the same length) as a WAV file in the given format.
pub fn write_wav(path: &Path, wav: &Wav, format: SampleFormat) -> Result<(), AudioError> {
    let nch = wav.channels.len();
    if nch == 0 || nch > u16::MAX as usize {
        return Err(AudioError("cannot write a WAV without channels".into()));
    }
    let frames = wav.frames();
    if wav.channels.iter().any(|c| c.len() != frames) {
        return Err(AudioError("all channels must have the same length".into()));
    }
    let spec = hound::WavSpec {
        channels: nch as u16,
        sample_rate: wav.sample_rate,
        bits_per_sample: match format {
            SampleFormat::Int16 => 16,
            SampleFormat::Float32 => 32,
        },
        sample_format: match format {
            SampleFormat::Int16 => hound::SampleFormat::Int,
            SampleFormat::Float32 => hound::SampleFormat::Float,
        },
    };
    let mut w = hound::WavWriter::create(path, spec).map_err(|e| describe(path, e))?;
    for f in 0..frames {
        for c in &wav.channels {
            let v = c[f];
            match format {
                SampleFormat::Int16 => {
                    let q = (v * 32768.0).round().clamp(-32768.0, 32767.0) as i16;
                    w.write_sample(q).map_err(|e| describe(path, e))?;
                }
                SampleFormat::Float32 => w.write_sample(v as f32).map_err(|e| describe(path, e))?,
            }
        }
    }
    w.finalize().map_err(|e| describe(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("aim-audio-test-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    #[test]
    fn round_trips_16_bit_and_float_multichannel() {
        let wav = Wav {
            sample_rate: 44_100,
            channels: vec![vec![0.0, 0.5, -0.5, 0.999], vec![0.1, -0.2, 0.3, -1.0]],
        };
        for (fmt, tol) in [
            (SampleFormat::Int16, 1.0 / 32768.0),
            (SampleFormat::Float32, 1e-7),
        ] {
            let p = tmp(&format!("rt-{fmt:?}.wav"));
            write_wav(&p, &wav, fmt).unwrap();
            let back = read_wav(&p).unwrap();
            assert_eq!(back.sample_rate, 44_100);
            assert_eq!(back.channels.len(), 2);
            for (a, b) in wav
                .channels
                .iter()
                .flatten()
                .zip(back.channels.iter().flatten())
            {
                assert!((a - b).abs() <= tol, "{a} vs {b}");
            }
        }
    }

    #[test]
    fn reads_24_bit() {
        let p = tmp("24.wav");
        let spec = hound::WavSpec {
            channels: 1,
            sample_rate: 48_000,
            bits_per_sample: 24,
            sample_format: hound::SampleFormat::Int,
        };
        let mut w = hound::WavWriter::create(&p, spec).unwrap();
        w.write_sample(1 << 22).unwrap();
        w.write_sample(-(1 << 23)).unwrap();
        w.finalize().unwrap();
        let back = read_wav(&p).unwrap();
        assert_eq!(back.channels[0], vec![0.5, -1.0]);
    }

    /// The former sample-by-sample decoding through hound's iterator: the reference.
    fn via_hound(p: &std::path::Path) -> Vec<Vec<f64>> {
        let mut r = hound::WavReader::open(p).unwrap();
        let spec = r.spec();
        let inter: Vec<f64> = match spec.sample_format {
            hound::SampleFormat::Float => r.samples::<f32>().map(|s| s.unwrap() as f64).collect(),
            hound::SampleFormat::Int => {
                let scale = 1.0 / (1u64 << (spec.bits_per_sample - 1)) as f64;
                r.samples::<i32>()
                    .map(|s| s.unwrap() as f64 * scale)
                    .collect()
            }
        };
        let n = spec.channels as usize;
        (0..n)
            .map(|c| inter.iter().skip(c).step_by(n).copied().collect())
            .collect()
    }

    #[test]
    fn bulk_decoding_equals_hound_for_every_format_it_reads() {
        use hound::SampleFormat::{Float, Int};
        // (format, valid bits, container bytes); 24 bits and 3 channels write WAVE_FORMAT_EXTENSIBLE.
        let formats = [
            (Int, 8, 1),
            (Int, 16, 2),
            (Int, 24, 3),
            (Int, 24, 4),
            (Int, 32, 4),
            (Float, 32, 4),
        ];
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for (fmt, bits, bytes) in formats {
            for nch in [1u16, 2, 3] {
                let p = tmp(&format!("fmt-{fmt:?}-{bits}-{bytes}-{nch}.wav"));
                let spec = hound::WavSpec {
                    channels: nch,
                    sample_rate: 44_100,
                    bits_per_sample: bits,
                    sample_format: fmt,
                };
                let ex = hound::WavSpecEx {
                    spec,
                    bytes_per_sample: bytes,
                };
                let mut w = hound::WavWriter::new_with_spec_ex(
                    std::io::BufWriter::new(std::fs::File::create(&p).unwrap()),
                    ex,
                )
                .unwrap();
                for i in 0..257 * nch as usize {
                    let r = next();
                    match fmt {
                        Float => w
                            .write_sample((r as i64 as f64 / i64::MAX as f64) as f32)
                            .unwrap(),
                        Int => {
                            // Full scale both ways, and the extremes of the range.
                            let v = (r >> (64 - bits)) as i64 - (1i64 << (bits - 1));
                            let v = match i {
                                0 => -(1i64 << (bits - 1)),
                                1 => (1i64 << (bits - 1)) - 1,
                                _ => v,
                            };
                            if bits == 8 {
                                w.write_sample(v as i8).unwrap()
                            } else {
                                w.write_sample(v as i32).unwrap()
                            }
                        }
                    }
                }
                w.finalize().unwrap();
                let got = read_wav(&p).unwrap();
                assert_eq!(got.sample_rate, 44_100);
                assert_eq!(got.channels, via_hound(&p), "{fmt:?} {bits}/{bytes} x{nch}");
                assert_eq!(got.frames(), 257);
            }
        }
    }

    #[test]
    fn bad_files_give_clear_errors() {
        let empty = tmp("empty.wav");
        std::fs::write(&empty, b"").unwrap();
        assert!(read_wav(&empty).unwrap_err().0.contains("empty"));
        let text = tmp("text.wav");
        std::fs::write(&text, b"this is not a wav file at all, just text").unwrap();
        assert!(read_wav(&text).unwrap_err().0.contains("not a valid WAV"));
        assert!(read_wav(&tmp("missing.wav"))
            .unwrap_err()
            .0
            .contains("no such file"));
        let good = tmp("good.wav");
        write_wav(
            &good,
            &Wav {
                sample_rate: 48_000,
                channels: vec![vec![0.25; 1000]],
            },
            SampleFormat::Int16,
        )
        .unwrap();
        let bytes = std::fs::read(&good).unwrap();
        let cut = tmp("cut.wav");
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        let e = read_wav(&cut).unwrap_err().0;
        assert!(e.contains("truncated"), "{e}");
        let nan = tmp("nan.wav");
        write_wav(
            &nan,
            &Wav {
                sample_rate: 48_000,
                channels: vec![vec![0.0, f64::NAN]],
            },
            SampleFormat::Float32,
        )
        .unwrap();
        assert!(read_wav(&nan).unwrap_err().0.contains("not a finite"));
    }
}
