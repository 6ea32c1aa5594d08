#!/bin/sh
# Peak memory (RSS) and time of `flexarm identify --data` on a 10-million-row CSV record:
# a PRBS on the simulated paper arm (linear twin, 1 ms, sensor noise 2e-4 rad/s), written by
# the ident crate's `make_record` example, identified with the H1 estimate at one mode.
# The baseline beside it: the same command on the first million rows (same run, same load).
#
#   cargo build --release -p flexarm && cargo build --release -p flexarm-ident --example make_record
#   sh crates/runner/benches/identify_10m_rows.sh
#
# FLEXARM and MAKE_RECORD override the binaries (e.g. target/debug/...); DIR the scratch folder.
#
# Measured (2 shared cores, load average ~20; the binary `cargo test` builds with
# [profile.test], opt-level 3):
#   10 000 000 rows (335 MB): peak RSS 168.7 MB, 4.3 s CPU (3.97 user), 304 windows of 65 536
#    1 000 000 rows  (33 MB): peak RSS  28.1 MB, 1.4 s CPU (1.41 user),  29 windows of 65 536
#   both 1008 lines, K 19.994 / 19.996, Td 0.200 s, modes within 0.01 %.
set -eu
BIN=${FLEXARM:-target/release/flexarm}
MAKE=${MAKE_RECORD:-target/release/examples/make_record}
DIR=${DIR:-${TMPDIR:-/tmp}/flexarm-10m}
mkdir -p "$DIR"
if [ ! -f "$DIR/prbs_10m.csv" ]; then
    "$MAKE" --excitation prbs --duration-s 10000 --dt-s 0.001 --noise-std 2e-4 --seed 1 \
        --out "$DIR/prbs_10m.csv"
fi
head -n 1000002 "$DIR/prbs_10m.csv" > "$DIR/prbs_1m.csv"
for f in prbs_1m prbs_10m; do
    echo "== $f ($(wc -c < "$DIR/$f.csv") bytes)"
    /usr/bin/time -v "$BIN" identify --data "$DIR/$f.csv" --modes 1 --estimator h1 \
        > "$DIR/$f.out" 2> "$DIR/$f.time" || true
    sed -n '1,11p' "$DIR/$f.out"
    grep -E "Maximum resident|Elapsed \(wall" "$DIR/$f.time"
done
