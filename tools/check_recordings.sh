#!/usr/bin/env bash
# Record every bundled world with `uwbsim run --out` and check each recording:
#   tools/check_recording.py  decodes every message with the official MCAP/protobuf readers,
#                             validates the JSON channels, checks topics, timing and metadata,
#                             and that foxglove/uwbsim-layout.json finds its topics and paths;
#   pymcap-cli doctor         checks the file against the MCAP container specification;
#   tools/check_live.py       joins a `uwbsim run --live` with an independent Foxglove WebSocket
#                             client (Python websockets) and checks it against the recording.
#
# Usage: tools/check_recordings.sh [WORLD.toml ...]      (default: worlds/*.toml)
#
# Environment:
#   UWBSIM            the binary (default target/release/uwbsim; build it first:
#                     cargo build --release -p uwb-sim --bin uwbsim)
#   UWBSIM_VENV       venv for the Python checkers (default target/venv-check); created and filled
#                     from tools/requirements-check.txt when missing or out of date
#   UWBSIM_DURATION   simulated seconds per world (default 20)
#   UWBSIM_OUT_DIR    keep the recordings here (default: a temporary directory, removed on
#                     success and kept on failure)
#   PYTHON            interpreter used to create the venv (default python3, needs >= 3.10)
#   CHECK_ARGS        extra arguments for check_recording.py (e.g. "--strict")
#
# Exits non-zero if any world fails to record or any check fails.
set -euo pipefail

cd "$(dirname "$0")/.."

UWBSIM=${UWBSIM:-target/release/uwbsim}
VENV=${UWBSIM_VENV:-target/venv-check}
DURATION=${UWBSIM_DURATION:-20}
PYTHON=${PYTHON:-python3}
REQS=tools/requirements-check.txt
read -r -a check_args <<<"${CHECK_ARGS:-}"

now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1fs", b - a }'; }
say() { printf '%s\n' "$*"; }
die() { printf 'check_recordings: %s\n' "$*" >&2; exit 2; }

# ---- venv ---------------------------------------------------------------------------------
t0=$(now)
req_hash=$(sha256sum "$REQS" | cut -d' ' -f1)
stamp="$VENV/.requirements-check.sha256"
if [[ -x "$VENV/bin/python" && -f "$stamp" && "$(cat "$stamp")" == "$req_hash" ]] &&
    "$VENV/bin/python" -c 'import mcap, mcap_protobuf, foxglove_schemas_protobuf, jsonschema, websockets' \
        2>/dev/null && [[ -x "$VENV/bin/pymcap-cli" ]]; then
    say "venv: $VENV up to date ($(elapsed "$t0"))"
else
    command -v "$PYTHON" >/dev/null || die "$PYTHON not found (set PYTHON)"
    "$PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 10))' ||
        die "$PYTHON is $("$PYTHON" -V 2>&1); the checkers need Python >= 3.10"
    if [[ ! -x "$VENV/bin/python" ]]; then
        "$PYTHON" -m venv "$VENV"
    fi
    "$VENV/bin/python" -m pip install -q --disable-pip-version-check -r "$REQS"
    printf '%s\n' "$req_hash" >"$stamp"
    say "venv: installed $REQS into $VENV ($(elapsed "$t0"))"
fi
PY="$VENV/bin/python"
DOCTOR="$VENV/bin/pymcap-cli"

# ---- the simulator ------------------------------------------------------------------------
[[ -x "$UWBSIM" ]] || die "$UWBSIM is missing; build it: cargo build --release -p uwb-sim --bin uwbsim (or set UWBSIM)"
"$UWBSIM" run --help 2>/dev/null | grep -q -- '--out' ||
    die "$UWBSIM run has no --out option (a build without the MCAP recorder?)"

# ---- worlds -------------------------------------------------------------------------------
if (($# > 0)); then
    worlds=("$@")
else
    shopt -s nullglob
    worlds=(worlds/*.toml)
    shopt -u nullglob
fi
((${#worlds[@]} > 0)) || die "no worlds to record"

if [[ -n "${UWBSIM_OUT_DIR:-}" ]]; then
    outdir=$UWBSIM_OUT_DIR
    mkdir -p "$outdir"
    keep=1
else
    outdir=$(mktemp -d "${TMPDIR:-/tmp}/uwbsim-recordings.XXXXXX")
    keep=0
fi

failed=0
declare -a rows=()
for world in "${worlds[@]}"; do
    name=$(basename "$world" .toml)
    mcap="$outdir/$name.mcap"
    log="$outdir/$name"
    say ""
    say "== $name ($world, ${DURATION}s)"

    t=$(now)
    if "$UWBSIM" run "$world" --duration "$DURATION" --out "$mcap" >"$log.run.log" 2>&1; then
        run_status="ok"
    else
        run_status="FAIL($?)"
    fi
    run_time=$(elapsed "$t")
    say "   record  $run_status  $run_time  $( [[ -f $mcap ]] && stat -c %s "$mcap" || echo 0) bytes"
    if [[ $run_status != ok ]]; then
        tail -n 20 "$log.run.log" | sed 's/^/     | /'
    fi

    check_status="skip" check_time="-" doctor_status="skip" doctor_time="-"
    if [[ -f $mcap ]]; then
        t=$(now)
        if "$PY" tools/check_recording.py --layout foxglove/uwbsim-layout.json "${check_args[@]}" \
            "$mcap" >"$log.check.log" 2>&1; then
            check_status="ok"
        else
            check_status="FAIL"
        fi
        check_time=$(elapsed "$t")
        say "   check   $check_status  $check_time  $(tail -n 1 "$log.check.log")"
        if [[ $check_status != ok ]]; then
            grep -E '^(FAIL |Traceback|check_recording)' "$log.check.log" | head -n 25 | sed 's/^/     | /' || true
        fi

        t=$(now)
        if COLUMNS=200 "$DOCTOR" doctor "$mcap" >"$log.doctor.log" 2>&1; then
            doctor_status="ok"
        else
            doctor_status="FAIL"
        fi
        doctor_time=$(elapsed "$t")
        say "   doctor  $doctor_status  $doctor_time  $(grep -v '^[[:space:]]*$' "$log.doctor.log" | tail -n 1)"
        if [[ $doctor_status != ok ]]; then
            grep -E '│ (error|warning) ' "$log.doctor.log" | head -n 15 | sed 's/^/     | /' || true
            grep -E 'failed' "$log.doctor.log" | head -n 5 | sed 's/^/     | /' || true
        fi
    fi

    if [[ $run_status != ok || $check_status != ok || $doctor_status != ok ]]; then
        failed=$((failed + 1))
    fi
    rows+=("$(printf '%-16s %-8s %-7s %-6s %-7s %-6s %-7s' "$name" "$run_status" "$run_time" \
        "$check_status" "$check_time" "$doctor_status" "$doctor_time")")
done

# ---- the CIR ----------------------------------------------------------------------------------
# A run with --cir: its recording carries /uwb/cir (checked with the rest), and the CIR CSV has its
# documented header and one row of 288 taps per received exchange.
say ""
say "== cir (worlds/office.toml --cir, ${DURATION}s)"
t=$(now)
cir_status="ok"
if "$UWBSIM" run worlds/office.toml --duration "$DURATION" --cir "$outdir/cir.csv" \
    --out "$outdir/cir.mcap" >"$outdir/cir.run.log" 2>&1 &&
    "$PY" tools/check_recording.py --layout foxglove/uwbsim-layout.json "${check_args[@]}" \
        "$outdir/cir.mcap" >"$outdir/cir.check.log" 2>&1 &&
    "$PY" - "$outdir/cir.csv" "$outdir/cir.mcap" >>"$outdir/cir.check.log" 2>&1 <<'PY'
import csv, sys
from mcap.reader import make_reader
rows = list(csv.DictReader(open(sys.argv[1])))
assert rows, "no rows"
taps = [k for k in rows[0] if k.startswith("CIR") and k[3:].isdigit()]
assert len(taps) == 288, len(taps)
for r in rows:
    assert 713 <= float(r["FP_IDX"]) < 1001, r["FP_IDX"]
    assert float(r["rx_dbm"]) >= float(r["fp_dbm"]) - 0.5, (r["rx_dbm"], r["fp_dbm"])
with open(sys.argv[2], "rb") as f:
    n = sum(1 for _ in make_reader(f).iter_messages(topics=["/uwb/cir"]))
assert n > 0, "no /uwb/cir messages"
print(f"cir: {len(rows)} CSV rows of {len(taps)} taps, {n} /uwb/cir messages")
PY
then
    :
else
    cir_status="FAIL"
    failed=$((failed + 1))
fi
say "   cir     $cir_status  $(elapsed "$t")  $(tail -n 1 "$outdir/cir.check.log" 2>/dev/null)"
if [[ $cir_status != ok ]]; then
    tail -n 20 "$outdir/cir.run.log" "$outdir/cir.check.log" 2>/dev/null | sed 's/^/     | /'
fi

# ---- live -------------------------------------------------------------------------------------
live_status="skip"
if "$UWBSIM" run --help 2>/dev/null | grep -q -- '--live'; then
    say ""
    say "== live (worlds/hall_follow.toml)"
    t=$(now)
    if "$PY" tools/check_live.py "$UWBSIM" worlds/hall_follow.toml "$outdir/live" >"$outdir/live.log" 2>&1; then
        live_status="ok"
    else
        live_status="FAIL"
        failed=$((failed + 1))
    fi
    say "   live    $live_status  $(elapsed "$t")"
    sed 's/^/     | /' "$outdir/live.log" | tail -n 12
else
    say ""
    say "== live: skipped ($UWBSIM was built without the \`live\` feature)"
fi

say ""
say "Summary ($(elapsed "$t0") total, recordings in $outdir):"
say "$(printf '%-16s %-8s %-7s %-6s %-7s %-6s %-7s' world record time check time doctor time)"
for row in "${rows[@]}"; do say "$row"; done

if ((failed > 0)); then
    say ""
    say "$failed of ${#worlds[@]} world(s) FAILED; logs and recordings kept in $outdir"
    exit 1
fi
say "all ${#worlds[@]} world(s) OK"
if ((keep == 0)); then
    rm -rf "$outdir"
fi
