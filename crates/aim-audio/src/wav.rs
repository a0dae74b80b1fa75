//! WAV files: read 8/16/24/32-bit integer or 32/64-bit float (WAVE_FORMAT_EXTENSIBLE included, valid
//! bits in wider containers, odd chunks with their pad byte), any channel count and rate; write
//! 16-bit or float.
//!
//! Every failure is an [`AudioError`] with one line a user can act on; nothing here panics.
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

pub use crate::error::AudioError;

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
/// The file is read in one go (at most [`crate::limits::MAX_AUDIO_BYTES`]), its chunks walked
/// here and its data chunk converted in bulk.
pub fn read_wav(path: &Path) -> Result<Wav, AudioError> {
    let bytes = crate::limits::read_bounded(path, crate::limits::MAX_AUDIO_BYTES, "recording")?;
    read_wav_bytes(&bytes, path)
}

/// The `fmt ` chunk's fields aim reads.
#[derive(Debug, Clone, Copy)]
struct Fmt {
    float: bool,
    channels: usize,
    rate: u32,
    /// Bytes per sample in the file (block align / channels).
    container: usize,
    /// Valid bits per sample (WAVE_FORMAT_EXTENSIBLE may hold fewer than the container).
    valid_bits: usize,
}

fn le16(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(
        b.get(at..at.checked_add(2)?)?.try_into().ok()?,
    ))
}

fn le32(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(
        b.get(at..at.checked_add(4)?)?.try_into().ok()?,
    ))
}

/// Parses a `fmt ` chunk body: PCM (1), IEEE float (3) and WAVE_FORMAT_EXTENSIBLE (0xFFFE) with
/// a PCM or float sub-format.
fn parse_fmt(b: &[u8], path: &Path) -> Result<Fmt, AudioError> {
    let bad = |m: &str| AudioError(format!("{}: not a valid WAV file ({m})", path.display()));
    let unsupported = |m: String| {
        AudioError(format!(
            "{}: this WAV encoding is not supported ({m}; aim reads 8/16/24/32-bit integer and 32/64-bit float PCM)",
            path.display()
        ))
    };
    let short = || bad("the fmt chunk is too short");
    let tag = le16(b, 0).ok_or_else(short)?;
    let channels = le16(b, 2).ok_or_else(short)? as usize;
    let rate = le32(b, 4).ok_or_else(short)?;
    let block_align = le16(b, 12).ok_or_else(short)? as usize;
    let bits = le16(b, 14).ok_or_else(short)? as usize;
    let (kind, valid_bits) = match tag {
        1 | 3 => (tag, bits),
        0xFFFE => {
            let valid = le16(b, 18).ok_or_else(|| bad("the extensible fmt chunk is too short"))?;
            let sub = le16(b, 24).ok_or_else(|| bad("the extensible fmt chunk is too short"))?;
            // A valid-bits field of 0 means "all of the container" (some writers leave it so).
            (sub, if valid == 0 { bits } else { valid as usize })
        }
        t => return Err(unsupported(format!("format tag {t:#06x}"))),
    };
    if channels == 0 {
        return Err(AudioError(format!(
            "{}: the WAV file declares no channels",
            path.display()
        )));
    }
    if rate == 0 {
        return Err(bad("the sample rate is 0 Hz"));
    }
    if block_align == 0 || !block_align.is_multiple_of(channels) {
        return Err(bad(
            "the block alignment is not a whole number of bytes per channel",
        ));
    }
    let container = block_align / channels;
    let float = match kind {
        1 => false,
        3 => true,
        t => return Err(unsupported(format!("sub-format {t:#06x}"))),
    };
    let ok = if float {
        matches!(container, 4 | 8) && valid_bits == 8 * container
    } else {
        (1..=4).contains(&container) && (1..=8 * container).contains(&valid_bits)
    };
    if !ok || bits > 8 * container {
        return Err(unsupported(format!(
            "{} {valid_bits} valid bits in {container}-byte samples",
            if float { "float" } else { "integer" }
        )));
    }
    Ok(Fmt {
        float,
        channels,
        rate,
        container,
        valid_bits,
    })
}

/// Walks the RIFF chunks (each odd-sized chunk followed by its pad byte): the `fmt ` chunk and the
/// data chunk's bytes, whole frames only. A data chunk reaching past the end is "truncated".
fn parse_riff<'a>(bytes: &'a [u8], path: &Path) -> Result<(Fmt, &'a [u8]), AudioError> {
    let bad = |m: &str| AudioError(format!("{}: not a valid WAV file ({m})", path.display()));
    if bytes.len() < 12 || &bytes[..4] != b"RIFF" || &bytes[8..12] != b"WAVE" {
        return Err(bad("no RIFF/WAVE header"));
    }
    let mut fmt = None;
    let mut data: Option<(usize, usize)> = None;
    let mut at = 12usize;
    while let (Some(id), Some(size)) = (bytes.get(at..at + 4), le32(bytes, at + 4)) {
        let body = at + 8;
        let size = size as usize;
        match id {
            b"fmt " => {
                let end = body.checked_add(size).filter(|&e| e <= bytes.len());
                let end = end.ok_or_else(|| {
                    AudioError(format!(
                        "{}: the WAV file is truncated (in its fmt chunk)",
                        path.display()
                    ))
                })?;
                fmt = Some(parse_fmt(&bytes[body..end], path)?);
            }
            b"data" if data.is_none() => data = Some((body, size)),
            _ => {}
        }
        if fmt.is_some() && data.is_some() {
            break;
        }
        // The pad byte after an odd-sized chunk (RIFF aligns chunks to 2 bytes).
        match body.checked_add(size).and_then(|e| e.checked_add(size & 1)) {
            Some(next) if next > at => at = next,
            _ => break,
        }
    }
    let fmt = fmt.ok_or_else(|| bad("no fmt chunk"))?;
    let (body, size) = data.ok_or_else(|| bad("no data chunk"))?;
    let frame = fmt.channels * fmt.container;
    let declared = size / frame * fmt.channels;
    if declared == 0 {
        return Err(AudioError(format!(
            "{}: the WAV file holds no samples",
            path.display()
        )));
    }
    let avail = bytes.len().saturating_sub(body) / frame * fmt.channels;
    if avail < declared {
        return Err(AudioError(format!(
            "{}: the WAV file is truncated ({avail} of {declared} samples present)",
            path.display()
        )));
    }
    if declared > crate::limits::MAX_SAMPLES {
        return Err(AudioError(format!(
            "{}: {declared} samples is over the limit of {}",
            path.display(),
            crate::limits::MAX_SAMPLES
        )));
    }
    Ok((fmt, &bytes[body..body + declared / fmt.channels * frame]))
}

/// Whether integer samples with padding bits are stored right-justified (the valid bits at the
/// bottom, the top bits zero or sign-extended, as some writers store them) instead of the
/// standard left-justified (valid bits on top, zero padding below): only when some sample's low
/// padding is non-zero and every sample's top bits are zero or its sign.
fn right_justified(data: &[u8], w: usize, valid: usize) -> bool {
    let pad = 8 * w - valid;
    if pad == 0 {
        return false;
    }
    let mut any_low = false;
    for s in data.chunks_exact(w) {
        let v = int_le(s, w) & ((1i64 << (8 * w)) - 1);
        if v & ((1i64 << pad) - 1) != 0 {
            any_low = true;
        }
        let top = v >> valid;
        let sign = (v >> (valid - 1)) & 1;
        if top != 0 && !(sign == 1 && top == (1i64 << pad) - 1) {
            return false;
        }
    }
    any_low
}

/// The low `valid` bits of a container, sign-extended.
fn low_bits(v: i64, valid: usize) -> i64 {
    let m = v & ((1i64 << valid) - 1);
    if m >= 1i64 << (valid - 1) {
        m - (1i64 << valid)
    } else {
        m
    }
}

/// A little-endian signed integer of `w` bytes (8-bit WAV is unsigned: offset by 128).
fn int_le(b: &[u8], w: usize) -> i64 {
    match w {
        1 => b[0] as i64 - 128,
        2 => i16::from_le_bytes([b[0], b[1]]) as i64,
        3 => (i32::from_le_bytes([0, b[0], b[1], b[2]]) >> 8) as i64,
        _ => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as i64,
    }
}

/// Decodes a WAV file held in memory; `path` only names it in errors.
pub fn read_wav_bytes(bytes: &[u8], path: &Path) -> Result<Wav, AudioError> {
    if bytes.is_empty() {
        return Err(AudioError(format!("{}: the file is empty", path.display())));
    }
    let (fmt, data) = parse_riff(bytes, path)?;
    let nch = fmt.channels;
    let w = fmt.container;
    let channels = if fmt.float {
        let ch = match w {
            4 => deinterleave::<4>(data, nch, |b| f32::from_le_bytes(b) as f64),
            _ => deinterleave::<8>(data, nch, f64::from_le_bytes),
        };
        check_finite(&ch, path)?;
        ch
    } else {
        if right_justified(data, w, fmt.valid_bits) {
            let v = fmt.valid_bits;
            let scale = 1.0 / (1u64 << (v - 1)) as f64;
            return Ok(Wav {
                sample_rate: fmt.rate,
                channels: match w {
                    1 => {
                        deinterleave::<1>(data, nch, |b| low_bits(int_le(&b, 1), v) as f64 * scale)
                    }
                    2 => {
                        deinterleave::<2>(data, nch, |b| low_bits(int_le(&b, 2), v) as f64 * scale)
                    }
                    3 => {
                        deinterleave::<3>(data, nch, |b| low_bits(int_le(&b, 3), v) as f64 * scale)
                    }
                    _ => {
                        deinterleave::<4>(data, nch, |b| low_bits(int_le(&b, 4), v) as f64 * scale)
                    }
                },
            });
        }
        let scale = 1.0 / (1u64 << (8 * w - 1)) as f64;
        match w {
            1 => deinterleave::<1>(data, nch, |b| int_le(&b, 1) as f64 * scale),
            2 => deinterleave::<2>(data, nch, |b| i16::from_le_bytes(b) as f64 * scale),
            3 => deinterleave::<3>(data, nch, |b| int_le(&b, 3) as f64 * scale),
            _ => deinterleave::<4>(data, nch, |b| i32::from_le_bytes(b) as f64 * scale),
        }
    };
    Ok(Wav {
        sample_rate: fmt.rate,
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

    /// A RIFF/WAVE file of these chunks written by hand, each odd chunk followed by its pad byte.
    fn riff(chunks: &[(&[u8; 4], Vec<u8>)]) -> Vec<u8> {
        let mut body = b"WAVE".to_vec();
        for (id, data) in chunks {
            body.extend_from_slice(*id);
            body.extend_from_slice(&(data.len() as u32).to_le_bytes());
            body.extend_from_slice(data);
            if data.len() % 2 == 1 {
                body.push(0);
            }
        }
        let mut out = b"RIFF".to_vec();
        out.extend_from_slice(&(body.len() as u32).to_le_bytes());
        out.extend(body);
        out
    }

    fn fmt_chunk(tag: u16, ch: u16, rate: u32, bytes: u16, bits: u16) -> Vec<u8> {
        let mut f = Vec::new();
        f.extend_from_slice(&tag.to_le_bytes());
        f.extend_from_slice(&ch.to_le_bytes());
        f.extend_from_slice(&rate.to_le_bytes());
        f.extend_from_slice(&(rate * (bytes * ch) as u32).to_le_bytes());
        f.extend_from_slice(&(bytes * ch).to_le_bytes());
        f.extend_from_slice(&bits.to_le_bytes());
        f
    }

    fn extensible(ch: u16, bytes: u16, bits: u16, valid: u16, sub: u16) -> Vec<u8> {
        let mut f = fmt_chunk(0xFFFE, ch, 48_000, bytes, bits);
        f.extend_from_slice(&22u16.to_le_bytes());
        f.extend_from_slice(&valid.to_le_bytes());
        f.extend_from_slice(&0u32.to_le_bytes());
        f.extend_from_slice(&sub.to_le_bytes());
        f.extend_from_slice(&[0, 0, 0, 0, 0x10, 0, 0x80, 0, 0, 0xaa, 0, 0x38, 0x9b, 0x71]);
        f
    }

    #[test]
    fn odd_chunk_with_its_pad_byte_is_read() {
        let data: Vec<u8> = [1000i16, -2000, 3000]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        for odd in [1usize, 3, 17] {
            let b = riff(&[
                (b"fmt ", fmt_chunk(1, 1, 44_100, 2, 16)),
                (b"LIST", vec![b'x'; odd]),
                (b"data", data.clone()),
            ]);
            let w = read_wav_bytes(&b, Path::new("odd.wav")).unwrap();
            assert_eq!(w.sample_rate, 44_100);
            assert_eq!(
                w.channels[0],
                vec![1000.0 / 32768.0, -2000.0 / 32768.0, 3000.0 / 32768.0]
            );
        }
        // An odd fmt chunk (a trailing extra byte) and its pad, then data.
        let mut f = fmt_chunk(1, 1, 8000, 2, 16);
        f.push(0);
        let b = riff(&[(b"fmt ", f), (b"data", data)]);
        assert_eq!(read_wav_bytes(&b, Path::new("o.wav")).unwrap().frames(), 3);
    }

    #[test]
    fn extensible_24_valid_bits_in_32_bit_containers_reads_the_top_bits() {
        // Left-justified as the format defines: valid bits on top, zero padding below.
        let vals = [0x40_0000i32, -0x80_0000, 0x12_3456, -1];
        let data: Vec<u8> = vals.iter().flat_map(|v| (v << 8).to_le_bytes()).collect();
        for ch in [1u16, 2] {
            let b = riff(&[
                (b"fmt ", extensible(ch, 4, 32, 24, 1)),
                (b"data", data.clone()),
            ]);
            let w = read_wav_bytes(&b, Path::new("x.wav")).unwrap();
            let want: Vec<f64> = vals.iter().map(|&v| v as f64 / (1 << 23) as f64).collect();
            let got: Vec<f64> = (0..vals.len())
                .map(|i| w.channels[i % ch as usize][i / ch as usize])
                .collect();
            assert_eq!(got, want, "{ch} channels");
        }
        // 20 valid bits in 24-bit containers, and float sub-format.
        let b = riff(&[
            (b"fmt ", extensible(1, 3, 24, 20, 1)),
            (b"data", vec![0x00, 0x00, 0x40]),
        ]);
        assert_eq!(
            read_wav_bytes(&b, Path::new("x.wav")).unwrap().channels[0],
            vec![0.5]
        );
        let b = riff(&[
            (b"fmt ", extensible(1, 4, 32, 32, 3)),
            (b"data", 0.25f32.to_le_bytes().to_vec()),
        ]);
        assert_eq!(
            read_wav_bytes(&b, Path::new("x.wav")).unwrap().channels[0],
            vec![0.25]
        );
    }

    #[test]
    fn float64_and_8_bit_and_malformed_headers() {
        let b = riff(&[
            (b"fmt ", fmt_chunk(3, 1, 8000, 8, 64)),
            (b"data", (-0.5f64).to_le_bytes().to_vec()),
        ]);
        assert_eq!(
            read_wav_bytes(&b, Path::new("x.wav")).unwrap().channels[0],
            vec![-0.5]
        );
        let b = riff(&[
            (b"fmt ", fmt_chunk(1, 1, 8000, 1, 8)),
            (b"data", vec![0, 128, 192]),
        ]);
        assert_eq!(
            read_wav_bytes(&b, Path::new("x.wav")).unwrap().channels[0],
            vec![-1.0, 0.0, 0.5]
        );
        for (f, want) in [
            (fmt_chunk(1, 0, 8000, 2, 16), "no channels"),
            (fmt_chunk(1, 1, 0, 2, 16), "0 Hz"),
            (fmt_chunk(0x55, 1, 8000, 2, 16), "not supported"),
            (fmt_chunk(1, 1, 8000, 2, 24), "not supported"),
            (fmt_chunk(3, 1, 8000, 2, 16), "not supported"),
            (fmt_chunk(1, 1, 8000, 2, 16)[..10].to_vec(), "too short"),
        ] {
            let b = riff(&[(b"fmt ", f), (b"data", vec![0; 8])]);
            let e = read_wav_bytes(&b, Path::new("x.wav")).unwrap_err().0;
            assert!(e.contains(want), "{want}: {e}");
        }
        let b = riff(&[(b"data", vec![0; 8])]);
        assert!(read_wav_bytes(&b, Path::new("x.wav"))
            .unwrap_err()
            .0
            .contains("no fmt"));
    }
}
