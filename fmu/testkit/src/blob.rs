//! White-box knowledge of the serialized FMU state (`fmi2SerializeFMUstate`), to build corrupt
//! and forged blobs: an 8-byte magic `AAFMU2S1`, a little-endian `u32` format version, a `u64`
//! payload length, a `u32` CRC-32 of the payload, then the JSON payload.

/// The header's magic.
pub const MAGIC: &[u8; 8] = b"AAFMU2S1";
/// Length of the header (magic, version, length, CRC).
pub const HEADER_LEN: usize = 8 + 4 + 8 + 4;

/// The JSON payload of a blob (panics if the blob is shorter than a header).
pub fn payload(blob: &[u8]) -> &[u8] {
    &blob[HEADER_LEN..]
}

/// The format version written in a blob's header.
pub fn version(blob: &[u8]) -> u32 {
    u32::from_le_bytes(blob[8..12].try_into().expect("4 bytes"))
}

/// A well-formed blob (header with the right length and checksum) around `payload`, with the
/// format version `version`.
pub fn frame(payload: &[u8], version: u32) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
    out.extend_from_slice(payload);
    out
}

/// The blob with `from` replaced by `to` in its payload, re-framed so that header and checksum
/// are valid again (a "forged" state: only the FMU's own validation can reject it). Panics if
/// `from` does not occur exactly once.
pub fn forge(blob: &[u8], from: &str, to: &str) -> Vec<u8> {
    let text = std::str::from_utf8(payload(blob)).expect("the payload is JSON");
    assert_eq!(
        text.matches(from).count(),
        1,
        "`{from}` must occur exactly once in the payload"
    );
    frame(text.replacen(from, to, 1).as_bytes(), version(blob))
}

/// The blob with its JSON payload edited by `edit` and re-framed (a forged state that still
/// parses: only the FMU's own validation of what it holds can reject it).
pub fn edit(blob: &[u8], edit: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
    let mut v: serde_json::Value =
        serde_json::from_slice(payload(blob)).expect("the payload is JSON");
    edit(&mut v);
    frame(
        &serde_json::to_vec(&v).expect("a JSON value serialises"),
        version(blob),
    )
}

/// The blob with the model's own state (the payload's `model` field, JSON text) edited by
/// `edit_model` and re-framed.
pub fn edit_model(blob: &[u8], edit_model: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
    edit(blob, |v| {
        let text = v["model"].as_str().expect("the model's state is JSON text");
        let mut m: serde_json::Value =
            serde_json::from_str(text).expect("the model's state is JSON");
        edit_model(&mut m);
        v["model"] = serde_json::Value::String(m.to_string());
    })
}
