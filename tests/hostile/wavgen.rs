//! A small WAV writer for the suite: RIFF chunks written by hand, so malformed and unusual
//! (odd-sized, extensible, 64-bit float) files can be made without the reader's own library.

/// A RIFF/WAVE file of these chunks, each odd-sized one followed by its pad byte.
pub fn riff(chunks: &[(&[u8; 4], Vec<u8>)]) -> Vec<u8> {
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

/// A `fmt ` chunk body: tag, channels, rate, bits per sample in containers of `bytes`.
pub fn fmt(tag: u16, channels: u16, rate: u32, bytes: u16, bits: u16) -> Vec<u8> {
    let mut f = Vec::new();
    f.extend_from_slice(&tag.to_le_bytes());
    f.extend_from_slice(&channels.to_le_bytes());
    f.extend_from_slice(&rate.to_le_bytes());
    f.extend_from_slice(&(rate * (bytes * channels) as u32).to_le_bytes());
    f.extend_from_slice(&(bytes * channels).to_le_bytes());
    f.extend_from_slice(&bits.to_le_bytes());
    f
}

/// The `fmt ` body and data bytes of a canonical 44-byte-header 16-bit mono WAV.
pub fn split(wav: &[u8]) -> (Vec<u8>, Vec<u8>) {
    let mut at = 12;
    let (mut f, mut d) = (Vec::new(), Vec::new());
    while at + 8 <= wav.len() {
        let size = u32::from_le_bytes(wav[at + 4..at + 8].try_into().unwrap()) as usize;
        let body = wav[at + 8..(at + 8 + size).min(wav.len())].to_vec();
        match &wav[at..at + 4] {
            b"fmt " => f = body,
            b"data" => d = body,
            _ => {}
        }
        at += 8 + size + size % 2;
    }
    (f, d)
}

/// 16-bit mono samples re-stored as WAVE_FORMAT_EXTENSIBLE with 24 valid bits in 32-bit
/// containers (valid bits on top, as the format defines), the rate of the base trace.
pub fn extensible_24_in_32(data16: &[u8]) -> Vec<u8> {
    let mut f = fmt(0xFFFE, 1, 48_000, 4, 32);
    f.extend_from_slice(&22u16.to_le_bytes()); // cbSize
    f.extend_from_slice(&24u16.to_le_bytes()); // valid bits
    f.extend_from_slice(&4u32.to_le_bytes()); // channel mask: front centre
                                              // KSDATAFORMAT_SUBTYPE_PCM.
    f.extend_from_slice(&[
        1, 0, 0, 0, 0, 0, 0x10, 0, 0x80, 0, 0, 0xaa, 0, 0x38, 0x9b, 0x71,
    ]);
    let mut d = Vec::new();
    for s in data16.chunks_exact(2) {
        let v = i16::from_le_bytes([s[0], s[1]]) as i32;
        // 24 valid bits (the 16-bit value, plus one extra low bit set) left-justified.
        let v24 = (v << 8) | 0x80;
        d.extend_from_slice(&(v24 << 8).to_le_bytes());
    }
    riff(&[(b"fmt ", f), (b"data", d)])
}

/// 16-bit mono samples as 64-bit IEEE float.
pub fn float64(data16: &[u8]) -> Vec<u8> {
    let f = fmt(3, 1, 48_000, 8, 64);
    let mut d = Vec::new();
    for s in data16.chunks_exact(2) {
        let v = i16::from_le_bytes([s[0], s[1]]) as f64 / 32768.0;
        d.extend_from_slice(&v.to_le_bytes());
    }
    riff(&[(b"fmt ", f), (b"data", d)])
}

/// Writes mono 16-bit PCM.
pub fn write_pcm16(p: &std::path::Path, rate: u32, x: &[f64]) {
    let d: Vec<u8> = x
        .iter()
        .flat_map(|v| ((v * 32768.0).round().clamp(-32768.0, 32767.0) as i16).to_le_bytes())
        .collect();
    std::fs::write(p, riff(&[(b"fmt ", fmt(1, 1, rate, 2, 16)), (b"data", d)])).unwrap();
}

/// Writes mono 32-bit float.
pub fn write_float(p: &std::path::Path, rate: u32, x: &[f64]) {
    let d: Vec<u8> = x.iter().flat_map(|&v| (v as f32).to_le_bytes()).collect();
    std::fs::write(p, riff(&[(b"fmt ", fmt(3, 1, rate, 4, 32)), (b"data", d)])).unwrap();
}

/// Uniform white noise of peak `amp`, seeded.
pub fn noise(n: usize, amp: f64, seed: u64) -> Vec<f64> {
    let mut s = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * amp
        })
        .collect()
}
