"""The MCAP record walk and every CRC a file carries, computed here with zlib from the file's
bytes (the PyPI reader, seeking, checks only the chunks'; it skips the attachments' and never reads
the summary's)."""
import struct
import zlib

from mcap.opcode import Opcode

MAGIC = b"\x89MCAP0\r\n"


def top_records(data):
    """(opcode, offset, body) of each top-level record of an MCAP file's bytes, in file order,
    up to and including the footer. Raises ValueError when the framing is broken."""
    if data[:8] != MAGIC or data[-8:] != MAGIC:
        raise ValueError("the file does not start and end with the MCAP magic")
    off, end = len(MAGIC), len(data) - len(MAGIC)
    while off < end:
        if off + 9 > end:
            raise ValueError(f"a record header at byte {off} runs into the closing magic")
        opcode, length = struct.unpack_from("<BQ", data, off)
        if off + 9 + length > end:
            raise ValueError(f"record 0x{opcode:02x} at byte {off} runs past the end")
        yield opcode, off, data[off + 9 : off + 9 + length]
        if opcode == Opcode.FOOTER:
            if off + 9 + length != end:
                raise ValueError(f"{end - off - 9 - length} bytes after the footer")
            return
        off += 9 + length
    raise ValueError("no footer")


def chunk_layout(body):
    """(compression, uncompressed size, uncompressed CRC, offset of the records in the body,
    their length) of a Chunk record's body."""
    size, crc, n = struct.unpack_from("<QII", body, 16)
    compression = bytes(body[32 : 32 + n]).decode()
    (length,) = struct.unpack_from("<Q", body, 32 + n)
    return compression, size, crc, 40 + n, length


def attachment_data_offset(body):
    """The offset of an Attachment record's data in its body (after log and create time, name,
    media type and data length)."""
    off = 16
    for _ in range(2):
        (n,) = struct.unpack_from("<I", body, off)
        off += 4 + n
    return off + 8


def uncompressed(compression, data, size):
    if compression == "":
        return bytes(data)
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(bytes(data), max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(bytes(data))
    raise ValueError(f"unknown compression {compression!r}")


def crc_problems(data):
    """(problems, what was checked) for every CRC an MCAP file's bytes carry (MCAP spec): each
    chunk's (crc32 of its uncompressed records), each attachment's (of its fields before the
    CRC), the data section's in DataEnd (of every byte before the DataEnd record) and the
    summary's in the Footer (of the bytes from the summary's start through the footer's
    summary_offset_start field). A zero CRC means "not computed" and is counted, not checked."""
    problems, checked, zero = [], {}, {}
    view = memoryview(data)

    def compare(kind, what, stored, computed):
        if stored == 0:
            zero[kind] = zero.get(kind, 0) + 1
            return
        got = computed()
        if got != stored:
            problems.append(f"CRC: {what}: computed {got:#010x}, the file says {stored:#010x}")
        else:
            checked[kind] = checked.get(kind, 0) + 1

    try:
        for opcode, off, body in top_records(view):
            if opcode == Opcode.CHUNK:
                compression, size, crc, start, length = chunk_layout(body)
                try:
                    records = uncompressed(compression, body[start : start + length], size)
                except Exception as e:  # noqa: BLE001 - any decompression error is a bad chunk
                    problems.append(f"CRC: chunk at byte {off}: its records do not decompress: {e}")
                    continue
                if len(records) != size:
                    problems.append(
                        f"CRC: chunk at byte {off}: {len(records)} uncompressed bytes,"
                        f" the chunk says {size}"
                    )
                compare("chunks", f"chunk at byte {off}", crc, lambda: zlib.crc32(records))
            elif opcode == Opcode.ATTACHMENT:
                (crc,) = struct.unpack_from("<I", body, len(body) - 4)
                compare("attachments", f"attachment at byte {off}", crc,
                        lambda: zlib.crc32(body[:-4]))
            elif opcode == Opcode.DATA_END:
                (crc,) = struct.unpack_from("<I", body)
                compare("data section", f"data section (bytes 0..{off})", crc,
                        lambda: zlib.crc32(view[:off]))
            elif opcode == Opcode.FOOTER:
                summary_start, _, crc = struct.unpack_from("<QQI", body)
                start = summary_start or off
                if not 0 < start <= off:
                    problems.append(f"CRC: the footer's summary start {summary_start} is outside"
                                    f" 1..{off}")
                    continue
                compare("summary", f"summary (bytes {start}..{off + 25}, through the footer)",
                        crc, lambda: zlib.crc32(view[start : off + 25]))
    except (ValueError, struct.error) as e:
        problems.append(f"CRC: cannot walk the records: {e}")
    done = ", ".join(f"{kind} {n}" for kind, n in checked.items()) or "none"
    unset = ", ".join(f"{kind} {n}" for kind, n in zero.items())
    return problems, f"CRCs checked: {done}" + (f"; zero (not computed): {unset}" if unset else "")
