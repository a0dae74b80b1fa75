//! Any recording a phone or laptop makes: WAV through the hound reader of [`crate::wav`] (every
//! hound format, WAVE_FORMAT_EXTENSIBLE included), everything else (m4a/AAC, FLAC, OGG/Vorbis, MP3)
//! through symphonia. Says which codec it was and whether it is lossy, so callers can warn.
use crate::wav::{read_wav, AudioError, Wav};
use std::fs::File;
use std::io::Read;
use std::path::Path;
use symphonia::core::audio::SampleBuffer;
use symphonia::core::codecs::{
    DecoderOptions, CODEC_TYPE_AAC, CODEC_TYPE_ALAC, CODEC_TYPE_FLAC, CODEC_TYPE_MP3,
    CODEC_TYPE_NULL, CODEC_TYPE_VORBIS,
};
use symphonia::core::errors::Error as SymError;
use symphonia::core::formats::FormatOptions;
use symphonia::core::io::MediaSourceStream;
use symphonia::core::meta::MetadataOptions;
use symphonia::core::probe::Hint;

/// What the file was, besides its samples.
#[derive(Debug, Clone, PartialEq)]
pub struct AudioInfo {
    /// Codec short name ("pcm" for WAV, "aac", "flac", "vorbis", "mp3", ...).
    pub codec: String,
    /// False for a perceptual (lossy) codec: AAC, Vorbis, MP3.
    pub lossless: bool,
    /// Average bit rate over the file, bit/s (file size over duration).
    pub bit_rate: f64,
    /// Packets the decoder could not decode and skipped (a damaged file).
    pub skipped_packets: usize,
}

/// A decoded recording and what it was.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded {
    /// The samples, as f64 in [-1, 1], one Vec per channel.
    pub wav: Wav,
    /// Codec and losslessness.
    pub info: AudioInfo,
}

/// True when the file starts like a RIFF/RF64 WAVE file.
fn is_wav(path: &Path) -> Result<bool, AudioError> {
    let mut f = File::open(path).map_err(|e| io_err(path, e))?;
    let mut head = [0u8; 12];
    let n = f.read(&mut head).map_err(|e| io_err(path, e))?;
    Ok(n == 12 && (&head[..4] == b"RIFF" || &head[..4] == b"RF64") && &head[8..12] == b"WAVE")
}

fn io_err(path: &Path, e: std::io::Error) -> AudioError {
    match e.kind() {
        std::io::ErrorKind::NotFound => AudioError(format!("{}: no such file", path.display())),
        _ => AudioError(format!("{}: {e}", path.display())),
    }
}

/// Reads a recording in any supported format; WAV goes to [`read_wav`], the rest to symphonia.
pub fn read_audio(path: &Path) -> Result<Decoded, AudioError> {
    let meta = std::fs::metadata(path).map_err(|e| io_err(path, e))?;
    if meta.is_dir() {
        return Err(AudioError(format!(
            "{}: is a folder, not a recording",
            path.display()
        )));
    }
    if meta.len() == 0 && meta.is_file() {
        return Err(AudioError(format!("{}: the file is empty", path.display())));
    }
    if meta.len() > crate::limits::MAX_AUDIO_BYTES {
        return Err(AudioError(format!(
            "{}: {} MiB is over the limit of {} MiB for a recording",
            path.display(),
            meta.len() >> 20,
            crate::limits::MAX_AUDIO_BYTES >> 20
        )));
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if is_wav(path)? || ext.as_deref() == Some("wav") {
        let wav = read_wav(path)?;
        let secs = wav.frames() as f64 / f64::from(wav.sample_rate.max(1));
        return Ok(Decoded {
            info: AudioInfo {
                codec: "pcm".into(),
                lossless: true,
                bit_rate: meta.len() as f64 * 8.0 / secs.max(1e-9),
                skipped_packets: 0,
            },
            wav,
        });
    }
    decode_other(path, ext.as_deref(), meta.len())
}

/// Decodes a non-WAV file with symphonia (gapless: encoder delay and padding trimmed where the
/// container says how much).
fn decode_other(path: &Path, ext: Option<&str>, bytes: u64) -> Result<Decoded, AudioError> {
    let p = path.display();
    let bad = |what: String| AudioError(format!("{p}: {what}"));
    let file = File::open(path).map_err(|e| io_err(path, e))?;
    let mss = MediaSourceStream::new(Box::new(file), Default::default());
    let mut hint = Hint::new();
    if let Some(e) = ext {
        hint.with_extension(e);
    }
    let fmt_opts = FormatOptions {
        enable_gapless: true,
        ..Default::default()
    };
    let probed = symphonia::default::get_probe()
        .format(&hint, mss, &fmt_opts, &MetadataOptions::default())
        .map_err(|e| {
            bad(format!(
                "not a recording aim can read ({e}); supported: WAV, FLAC, OGG/Vorbis, MP3, M4A/MP4 (AAC)"
            ))
        })?;
    let mut format = probed.format;
    let track = format
        .tracks()
        .iter()
        .find(|t| t.codec_params.codec != CODEC_TYPE_NULL)
        .ok_or_else(|| bad("the file holds no audio track".into()))?;
    let track_id = track.id;
    let codec = track.codec_params.codec;
    let params = track.codec_params.clone();
    let mut decoder = symphonia::default::get_codecs()
        .make(&params, &DecoderOptions::default())
        .map_err(|e| bad(format!("its codec cannot be decoded ({e})")))?;
    let name = symphonia::default::get_codecs()
        .get_codec(codec)
        .map_or("unknown", |d| d.short_name)
        .to_string();
    let lossless = matches!(codec, CODEC_TYPE_FLAC | CODEC_TYPE_ALAC)
        || !matches!(codec, CODEC_TYPE_AAC | CODEC_TYPE_MP3 | CODEC_TYPE_VORBIS);
    let mut rate = params.sample_rate.unwrap_or(0);
    let mut channels: Vec<Vec<f64>> = Vec::new();
    let mut buf: Option<SampleBuffer<f32>> = None;
    let mut skipped = 0usize;
    loop {
        let packet = match format.next_packet() {
            Ok(p) => p,
            Err(SymError::IoError(e)) if e.kind() == std::io::ErrorKind::UnexpectedEof => break,
            Err(SymError::ResetRequired) => break,
            Err(e) => return Err(bad(format!("the file is damaged ({e})"))),
        };
        if packet.track_id() != track_id {
            continue;
        }
        let decoded = match decoder.decode(&packet) {
            Ok(d) => d,
            Err(SymError::DecodeError(_)) => {
                skipped += 1;
                continue;
            }
            Err(e) => return Err(bad(format!("decoding failed ({e})"))),
        };
        let spec = *decoded.spec();
        let nch = spec.channels.count();
        if nch == 0 {
            continue;
        }
        if channels.is_empty() {
            channels = vec![Vec::new(); nch];
            rate = spec.rate;
        } else if nch != channels.len() || spec.rate != rate {
            return Err(bad("the channel count or rate changes mid-file".into()));
        }
        let cap = decoded.capacity() as u64;
        let b = match &mut buf {
            Some(b) if b.capacity() as u64 >= cap * nch as u64 => b,
            _ => buf.insert(SampleBuffer::new(cap, spec)),
        };
        b.copy_interleaved_ref(decoded);
        if channels[0].len().saturating_add(b.samples().len() / nch) * nch
            > crate::limits::MAX_SAMPLES
        {
            return Err(bad(format!(
                "more than the limit of {} decoded samples",
                crate::limits::MAX_SAMPLES
            )));
        }
        for frame in b.samples().chunks_exact(nch) {
            for (c, &v) in channels.iter_mut().zip(frame) {
                c.push(f64::from(v));
            }
        }
    }
    let frames = channels.first().map_or(0, Vec::len);
    if frames == 0 || rate == 0 {
        return Err(bad("the file holds no audio samples".into()));
    }
    if channels.iter().flatten().any(|v| !v.is_finite()) {
        return Err(bad("the decoded samples are not finite".into()));
    }
    let secs = frames as f64 / f64::from(rate);
    Ok(Decoded {
        wav: Wav {
            sample_rate: rate,
            channels,
        },
        info: AudioInfo {
            codec: name,
            lossless,
            bit_rate: bytes as f64 * 8.0 / secs,
            skipped_packets: skipped,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wav::{write_wav, SampleFormat};

    fn tmp(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("aim-decode-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    #[test]
    fn wav_goes_through_hound_whatever_the_extension() {
        let p = tmp("named.m4a");
        let w = Wav {
            sample_rate: 44_100,
            channels: vec![vec![0.25, -0.5, 0.0], vec![0.0, 0.125, 0.5]],
        };
        write_wav(&p, &w, SampleFormat::Float32).unwrap();
        let d = read_audio(&p).unwrap();
        assert_eq!(d.wav, w);
        assert_eq!(d.info.codec, "pcm");
        assert!(d.info.lossless);
    }

    #[test]
    fn garbage_empty_and_missing_files_are_one_line_errors() {
        let g = tmp("garbage.m4a");
        std::fs::write(&g, b"this is not audio at all, just some text bytes").unwrap();
        let e = read_audio(&g).unwrap_err().0;
        assert!(e.contains("not a recording aim can read"), "{e}");
        let z = tmp("empty.flac");
        std::fs::write(&z, b"").unwrap();
        assert!(read_audio(&z).unwrap_err().0.contains("empty"));
        let m = read_audio(Path::new("/nonexistent/x.mp3")).unwrap_err().0;
        assert!(m.contains("no such file"), "{m}");
        assert!(!e.contains('\n'));
    }
}
