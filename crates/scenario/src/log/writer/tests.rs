//! Unit tests of the MCAP writer.

use super::buffered::first_non_finite;
use super::*;
use serde_json::json;

#[test]
fn non_finite_paths_name_the_field() {
    let v = serde_json::to_value(json!({"a": {"b": [1.0, f64::NAN]}})).expect("value");
    assert_eq!(
        first_non_finite(&v, &mut String::new()).as_deref(),
        Some("a.b[1]")
    );
    assert_eq!(first_non_finite(&json!({"a": 1}), &mut String::new()), None);
}

#[test]
fn temp_path_appends_the_pid_and_tmp() {
    assert_eq!(
        temp_path_for(Path::new("out/a.mcap")),
        PathBuf::from(format!("out/a.mcap.{}.tmp", std::process::id()))
    );
    assert_eq!(
        interrupted_path(Path::new("out/a.mcap")),
        PathBuf::from("out/a.interrupted.mcap")
    );
}

#[test]
fn stale_temporary_files_of_dead_processes_are_removed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let final_path = dir.path().join("a.mcap");
    // A pid that cannot be running (above the kernel's pid_max), ours, a legacy name,
    // an interrupted twin's, and an unrelated file.
    let dead = dir.path().join("a.mcap.4294967295.tmp");
    let ours = temp_path_for(&final_path);
    let legacy = dir.path().join("a.mcap.tmp");
    let twin = dir.path().join("a.interrupted.mcap.4294967294.tmp");
    let other = dir.path().join("b.mcap.4294967295.tmp");
    for p in [&dead, &ours, &legacy, &twin, &other] {
        std::fs::write(p, b"x").expect("write");
    }
    assert_eq!(clean_stale_temps(&final_path), 3);
    assert!(!dead.exists() && !legacy.exists() && !twin.exists());
    assert!(ours.exists() && other.exists());
}

#[test]
fn many_chunks_and_chunks_after_metadata_read_back_in_order() {
    for compression in [LogCompression::Zstd, LogCompression::None] {
        chunks_read_back(compression);
    }
}

fn chunks_read_back(compression: LogCompression) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("big.mcap");
    let mut log = McapLog::create_with(&path, compression).expect("create");
    let a = log.channel("/a", "s", "{}").expect("a");
    let b = log.channel("/b", "s", "{}").expect("b");
    let payload = vec![b'x'; 1000];
    // ~3 MB of messages: several chunks through the compression thread.
    for k in 0..3000u64 {
        log.write_now(if k % 3 == 0 { a } else { b }, k, &payload)
            .expect("message");
    }
    log.metadata("m", BTreeMap::from([("k".into(), "v".into())]))
        .expect("metadata");
    // A message after the metadata goes into a chunk written on this thread.
    log.write_now(a, 3000, b"{}").expect("late message");
    let finished = log.finish().expect("finish");
    assert_eq!(finished.message_count, 3001);
    let bytes = std::fs::read(&path).expect("read");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("has a summary");
    let stats = summary.stats.as_ref().expect("stats");
    assert_eq!(stats.message_count, 3001);
    assert!(stats.chunk_count >= 3, "{} chunks", stats.chunk_count);
    assert_eq!(stats.metadata_count, 1);
    let times: Vec<u64> = mcap::MessageStream::new(&bytes)
        .expect("stream")
        .map(|m| m.expect("message").log_time)
        .collect();
    assert_eq!(times, (0..=3000).collect::<Vec<u64>>());
    // Every CRC the writer computes (chunks, data section, summary section) checks out, and
    // a byte flipped in the data section or in the summary is caught.
    assert_eq!(crc_checked_messages(&bytes).expect("CRCs"), 3001);
    let footer_at = bytes.len() - 8 - 29;
    let summary_start = u64::from_le_bytes(
        bytes[footer_at + 9..footer_at + 17]
            .try_into()
            .expect("u64"),
    );
    let summary_start = usize::try_from(summary_start).expect("offset");
    for at in [bytes.len() / 2, summary_start + 20] {
        let mut broken = bytes.clone();
        broken[at] ^= 0x01;
        assert!(
            crc_checked_messages(&broken).is_err(),
            "flipped byte at {at} of {}",
            bytes.len()
        );
    }
    // Indexed reads (chunk and message indexes) agree.
    let mut indexed = 0;
    for chunk in &summary.chunk_indexes {
        indexed += summary
            .read_message_indexes(&bytes, chunk)
            .expect("message indexes")
            .values()
            .map(Vec::len)
            .sum::<usize>();
    }
    assert_eq!(indexed, 3001);
    let expected = match compression {
        LogCompression::Zstd => "zstd",
        LogCompression::None => "",
    };
    let (mut stored, mut raw) = (0, 0);
    for chunk in &summary.chunk_indexes {
        assert_eq!(chunk.compression, expected);
        stored += chunk.compressed_size;
        raw += chunk.uncompressed_size;
    }
    match compression {
        LogCompression::None => assert_eq!(stored, raw),
        // 1000 × 'x' compresses well.
        LogCompression::Zstd => assert!(stored * 10 < raw, "{stored} of {raw}"),
    }
}

/// The messages of `bytes` read with every CRC validated.
fn crc_checked_messages(bytes: &[u8]) -> Result<usize, mcap::McapError> {
    let options = mcap::sans_io::LinearReaderOptions::default()
        .with_validate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true);
    mcap::io::MessageReader::new_with_options(bytes, options).try_fold(0, |n, m| m.map(|_| n + 1))
}

#[test]
fn a_write_error_in_the_compression_thread_is_reported_at_the_next_chunk() {
    // A file opened read-only: the header sits in the write buffer, and the first chunk
    // (larger than the buffer) fails to write in the compression thread.
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("ro.mcap");
    std::fs::write(&path, b"").expect("create");
    let file = std::fs::File::open(&path).expect("open read-only");
    let mut mcap = file::McapFile::new(file, "", "test", LogCompression::None).expect("header");
    let schema = mcap.add_schema("s", "jsonschema", b"{}").expect("schema");
    let channel = mcap.add_channel(schema, "/a", "json").expect("channel");
    let payload = vec![b'x'; 1000];
    // Twenty chunks' worth of messages: the failure must surface long before the end.
    let failed_at = (0..20_000u64).find(|&k| mcap.message(channel, 0, k, &payload).is_err());
    let failed_at = failed_at.expect("a message call reports the failed write");
    assert!(failed_at < 5_000, "reported only at message {failed_at}");
}
