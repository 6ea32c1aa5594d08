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
fn an_interrupted_log_is_never_named_like_a_complete_one() {
    assert_eq!(
        interrupted_path(Path::new("out/a.mcap")),
        PathBuf::from("out/a.mcap.interrupted")
    );
    // The complete log of a scene `a.interrupted.toml` is `a.interrupted.mcap`; complete
    // logs end in `.mcap`, interrupted ones never do.
    for name in [
        "a.mcap",
        "a.interrupted.mcap",
        "a.mcap.interrupted",
        "x",
        ".mcap",
    ] {
        let p = interrupted_path(Path::new(name));
        assert!(!p.to_string_lossy().ends_with(".mcap"), "{}", p.display());
        assert_ne!(p, Path::new(name));
    }
}

#[test]
fn temporary_names_are_new_unpredictable_files_in_the_destination_folder() {
    let dir = tempfile::tempdir().expect("tempdir");
    let final_path = dir.path().join("a.mcap");
    let (_f1, t1) = temp::create_temp(&final_path).expect("first");
    let (_f2, t2) = temp::create_temp(&final_path).expect("second");
    assert_ne!(
        t1.to_path_buf(),
        t2.to_path_buf(),
        "two writers never share a name"
    );
    for t in [&t1, &t2] {
        assert_eq!(t.parent(), Some(dir.path()));
        let name = t.file_name().expect("name").to_string_lossy().into_owned();
        let prefix = format!(".a.mcap.{}.", std::process::id());
        assert!(
            name.starts_with(&prefix) && name.ends_with(".tmp"),
            "{name}"
        );
        // At least 12 random characters between the pid and `.tmp`.
        assert!(name.len() >= prefix.len() + 12 + 4, "{name}");
    }
}

#[cfg(unix)]
#[test]
fn planted_symlinks_are_never_followed() {
    use std::os::unix::fs::symlink;
    let dir = tempfile::tempdir().expect("tempdir");
    let victim = dir.path().join("victim");
    std::fs::write(&victim, b"precious").expect("victim");
    let final_path = dir.path().join("a.mcap");
    // Every name an earlier version used, and the names this one could be guessed to use.
    let pid = std::process::id();
    let planted: Vec<PathBuf> = [
        format!("a.mcap.{pid}.tmp"),
        "a.mcap.tmp".into(),
        format!(".a.mcap.{pid}.tmp"),
        format!(".a.mcap.{pid}.000000000000.tmp"),
        format!("a.interrupted.mcap.{pid}.tmp"),
    ]
    .iter()
    .map(|n| dir.path().join(n))
    .collect();
    for p in &planted {
        symlink(&victim, p).expect("plant");
    }
    let mut log = McapLog::create(&final_path).expect("create");
    let ch = log.channel("/a", "s", "{}").expect("channel");
    log.write_now(ch, 1, b"{}").expect("message");
    let done = log.finish().expect("finish");
    assert_eq!(done.path, final_path);
    assert_eq!(std::fs::read(&victim).expect("victim"), b"precious");
    assert!(
        std::fs::symlink_metadata(&final_path)
            .expect("log")
            .is_file()
    );

    // A symlink at the final path (or the interrupted path) is refused, not replaced.
    for target in [
        dir.path().join("b.mcap"),
        interrupted_path(&dir.path().join("b.mcap")),
    ] {
        symlink(&victim, &target).expect("plant final");
        let mut log = McapLog::create(dir.path().join("b.mcap")).expect("create");
        log.set_final_path(&target);
        let tmp = log.temp_path().to_path_buf();
        let err = log.finish().expect_err("a symlink at the final path");
        assert!(err.to_string().contains("not a regular file"), "{err}");
        assert!(
            std::fs::symlink_metadata(&target)
                .expect("link")
                .is_symlink()
        );
        assert!(!tmp.exists(), "temporary file removed");
    }
    assert_eq!(std::fs::read(&victim).expect("victim"), b"precious");
    // The clean-up removes the planted links (never their target).
    assert!(clean_stale_temps(&final_path) >= 3);
    assert_eq!(std::fs::read(&victim).expect("victim"), b"precious");
}

#[test]
fn the_interrupted_log_of_x_leaves_the_complete_log_of_x_interrupted_alone() {
    let dir = tempfile::tempdir().expect("tempdir");
    let write = |final_path: &Path, payload: &[u8]| {
        let mut log = McapLog::create(final_path).expect("create");
        let ch = log.channel("/a", "s", "{}").expect("channel");
        log.write_now(ch, 1, payload).expect("message");
        log
    };
    // The complete log of `x.interrupted.toml`.
    let complete = dir.path().join("x.interrupted.mcap");
    write(&complete, b"{\"complete\":1}")
        .finish()
        .expect("complete");
    let before = std::fs::read(&complete).expect("read");
    // `x.toml`'s run is interrupted: its partial log goes to the interrupted path.
    let mut partial = write(&dir.path().join("x.mcap"), b"{}");
    partial.set_final_path(interrupted_path(&dir.path().join("x.mcap")));
    let done = partial.finish().expect("partial");
    assert_ne!(done.path, complete);
    assert_eq!(std::fs::read(&complete).expect("read"), before);
}

#[test]
fn stale_temporary_files_of_dead_processes_are_removed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let final_path = dir.path().join("a.mcap");
    // Legacy names: a pid that cannot be running (above the kernel's pid_max), ours, a
    // legacy name, an interrupted twin's (old and new names), and an unrelated file.
    let dead = dir.path().join("a.mcap.4294967295.tmp");
    let ours = dir
        .path()
        .join(format!("a.mcap.{}.tmp", std::process::id()));
    let legacy = dir.path().join("a.mcap.tmp");
    let twin = dir.path().join("a.interrupted.mcap.4294967294.tmp");
    let new_twin = dir.path().join("a.mcap.interrupted.4294967294.tmp");
    let other = dir.path().join("b.mcap.4294967295.tmp");
    for p in [&dead, &ours, &legacy, &twin, &new_twin, &other] {
        std::fs::write(p, b"x").expect("write");
    }
    // Current names: one a killed process left (nobody holds its lock), one being written.
    let abandoned = dir.path().join(".a.mcap.4294967295.abcdefabcdef.tmp");
    std::fs::write(&abandoned, b"x").expect("write");
    let (_held, live) = temp::create_temp(&final_path).expect("live");
    let (_held_twin, live_twin) =
        temp::create_temp(&interrupted_path(&final_path)).expect("live twin");
    assert_eq!(clean_stale_temps(&final_path), 5);
    assert!(!dead.exists() && !legacy.exists() && !twin.exists() && !new_twin.exists());
    assert!(!abandoned.exists());
    assert!(ours.exists() && other.exists() && live.exists() && live_twin.exists());
}

#[test]
fn many_chunks_and_chunks_after_metadata_read_back_in_order() {
    for compression in [Compression::Zstd, Compression::None] {
        chunks_read_back(compression);
    }
}

fn chunks_read_back(compression: Compression) {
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
        Compression::Zstd => "zstd",
        Compression::None => "",
    };
    let (mut stored, mut raw) = (0, 0);
    for chunk in &summary.chunk_indexes {
        assert_eq!(chunk.compression, expected);
        stored += chunk.compressed_size;
        raw += chunk.uncompressed_size;
    }
    match compression {
        Compression::None => assert_eq!(stored, raw),
        // 1000 × 'x' compresses well.
        Compression::Zstd => assert!(stored * 10 < raw, "{stored} of {raw}"),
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
fn a_write_error_is_reported_within_the_first_chunk() {
    // A file opened read-only: the header sits in the write buffer, and the first chunk
    // fails to write when the buffer is flushed (at the latest when it is full).
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("ro.mcap");
    std::fs::write(&path, b"").expect("create");
    let file = std::fs::File::open(&path).expect("open read-only");
    let mut log = McapLog::start(
        dir.path().join("final.mcap"),
        TempPath::try_from_path(path).expect("temp path"),
        file,
        Compression::None,
    )
    .expect("header");
    let payload = vec![b'x'; 1000];
    // Twenty chunks' worth of messages: the failure must surface long before the end (the
    // channel's own records may already be the first write that fails).
    let failed_at = match log.channel("/a", "s", "{}") {
        Err(_) => Some(0),
        Ok(channel) => (0..20_000u64).find(|&k| log.write_now(channel, k, &payload).is_err()),
    };
    let failed_at = failed_at.expect("a message call reports the failed write");
    assert!(failed_at < 5_000, "reported only at message {failed_at}");
}
