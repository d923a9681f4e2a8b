#!/usr/bin/env bash
# The container recipes, checked as far as a machine without a Docker engine allows:
#   - the Dockerfile parses (dockerfile-parse); its last stage copies the binary from the build stage;
#     every COPY source in the build context exists and is not excluded by .dockerignore;
#   - the build stage's RUN commands run here, in the repository (the toolchain of this machine in
#     place of the image's), and the binary they make answers --help;
#   - the README's Kubernetes Indexed Job validates against the Kubernetes API schema
#     (kubernetes-validate --strict), and the study it runs is in the image's working directory.
# Usage: tools/check_container.sh     (UWBSIM_VENV: venv with tools/requirements-check.txt, default
#                                      target/venv-check, as tools/check_recordings.sh makes it)
set -euo pipefail
cd "$(dirname "$0")/.."

VENV=${UWBSIM_VENV:-target/venv-check}
PY="$VENV/bin/python"
fail() { printf 'check_container: FAIL: %s\n' "$*" >&2; exit 1; }
"$PY" -c 'import dockerfile_parse, kubernetes_validate' 2>/dev/null ||
    fail "$PY lacks dockerfile-parse or kubernetes-validate (pip install -r tools/requirements-check.txt)"

work=$(mktemp -d "${TMPDIR:-/tmp}/uwbsim-container.XXXXXX")
trap 'rm -rf "$work"' EXIT

# The Dockerfile's structure; its build stage's RUN commands into a script.
"$PY" - "$work/build.sh" <<'PY'
import fnmatch, os, sys
from dockerfile_parse import DockerfileParser

d = DockerfileParser(path="Dockerfile")
ins = d.structure
stages, cur = [], None
for i in ins:
    if i["instruction"] == "FROM":
        cur = {"from": i["value"], "ins": []}
        stages.append(cur)
    elif cur is not None:
        cur["ins"].append(i)
assert len(stages) >= 2, "expected a build stage and a runtime stage"
ignore = [l.strip() for l in open(".dockerignore") if l.strip() and not l.startswith("#")]
def ignored(path):
    first = path.strip("./").split("/")[0]
    return any(fnmatch.fnmatch(first, p) for p in ignore)
build, runtime = stages[0], stages[-1]
for i in build["ins"]:
    if i["instruction"] == "COPY":
        *srcs, _dst = i["value"].split()
        for s in srcs:
            assert s == "." or (os.path.exists(s) and not ignored(s)), f"COPY {s}: not in the build context"
for needed in ("Cargo.toml", "Cargo.lock", "sim", "localize", "worlds"):
    assert not ignored(needed), f".dockerignore excludes {needed}"
copies = [i["value"] for i in runtime["ins"] if i["instruction"] == "COPY"]
assert any(c.startswith("--from=") and "target/release/uwbsim" in c for c in copies), "the runtime stage does not copy the binary"
assert any("/worlds" in c for c in copies), "the runtime stage does not copy the worlds"
workdir = [i["value"] for i in runtime["ins"] if i["instruction"] == "WORKDIR"]
assert workdir, "the runtime stage has no WORKDIR"
runs = [i["value"] for i in build["ins"] if i["instruction"] == "RUN"]
assert runs, "the build stage has no RUN"
with open(sys.argv[1], "w") as f:
    f.write("set -euo pipefail\n" + "\n".join(runs) + "\n")
print(f"check_container: Dockerfile: {len(stages)} stages ({build['from']} → {runtime['from']}), WORKDIR {workdir[-1]}; build step: {' && '.join(runs)}")
PY

# The build step, here.
t0=$(date +%s)
bash "$work/build.sh" >"$work/build.log" 2>&1 || { tail -n 20 "$work/build.log"; fail "the Dockerfile's build step failed"; }
target/release/uwbsim --help >/dev/null || fail "the built binary does not run"
# The runtime image is debian:bookworm-slim: the binary may need only what its base libc package holds.
extra=$(ldd target/release/uwbsim | awk '{ print $1 }' |
    grep -v -E '^(linux-vdso\.so\.1|libc\.so\.6|libm\.so\.6|libgcc_s\.so\.1|/lib64/ld-linux-x86-64\.so\.2)$' || true)
[[ -z $extra ]] || fail "the binary needs libraries the slim image lacks: $extra"
printf 'check_container: build step ran here in %s s; target/release/uwbsim answers --help\n' "$(( $(date +%s) - t0 ))"

# The README's Kubernetes Job.
awk '/^A Kubernetes Indexed Job/ { m = 1; next }
     m && /^```yaml$/ { b = 1; next }
     b && /^```$/ { exit }
     b { print }' README.md >"$work/job.yaml"
grep -q '^kind: Job' "$work/job.yaml" || fail "no Kubernetes Job in README.md"
"$VENV/bin/kubernetes-validate" --strict "$work/job.yaml" || fail "the README's Kubernetes Job does not validate"
study=$(grep -o 'worlds/studies/[A-Za-z0-9_]*\.toml' "$work/job.yaml" | head -n 1)
[[ -f $study ]] || fail "the Job runs $study, which the image's worlds do not hold"
printf 'check_container: the README'"'"'s Kubernetes Job validates (strict) and runs %s, shipped in the image\n' "$study"
