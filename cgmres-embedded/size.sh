#!/usr/bin/env bash
# Builds the controller as a no-std static library (feature `staticlib`, panic = abort), links
# it into a C program that starts it and runs 2 s of updates at the rest state, runs that, and
# reports the code size: the static library's bytes, and the text the controller adds to a
# linked program (the program's text minus that of the same program without the controller,
# both linked with --gc-sections).
set -euo pipefail
cd "$(dirname "$0")/.."
out=target/embedded
export CARGO_PROFILE_RELEASE_PANIC=abort CARGO_PROFILE_RELEASE_DEBUG=0
cargo rustc -q -p cgmres-embedded --release --features staticlib --crate-type staticlib \
  --target-dir "$out"
lib="$out/release/libcgmres_embedded.a"
mkdir -p "$out/c"
cat > "$out/c/run.c" <<'C'
#include <math.h>
#include <stdio.h>
void *cgmres_cartpole_new(void);
int cgmres_cartpole_start(void *c, double t, const double *x);
int cgmres_cartpole_update(void *c, double t, const double *x, double *u);
unsigned long cgmres_heap_used(void);
int main(void) {
  double x[4] = {0, 0, 0, 0}, u = 0, umax = 0;
  void *c = cgmres_cartpole_new();
  if (!c || cgmres_cartpole_start(c, 0.0, x) != 0) return 1;
  for (int k = 0; k < 2000; k++) {
    if (cgmres_cartpole_update(c, k * 1e-3, x, &u) != 0) return 2;
    if (fabs(u) > umax) umax = fabs(u);
  }
  printf("2000 updates, max |u| = %.3f, heap in use %lu bytes\n", umax, cgmres_heap_used());
  return umax > 0.0 && umax <= 15.0 ? 0 : 3;
}
C
cat > "$out/c/empty.c" <<'C'
#include <math.h>
#include <stdio.h>
int main(void) { printf("%.3f\n", fabs(-1.0)); return 0; }
C
cc -O2 -ffunction-sections "$out/c/run.c" "$lib" -Wl,--gc-sections -lm -o "$out/c/run"
cc -O2 -ffunction-sections "$out/c/empty.c" -Wl,--gc-sections -lm -o "$out/c/empty"
"$out/c/run"
text() { size -A "$1" | awk '$1 == ".text" { print $2 }'; }
echo "static library: $(stat -c %s "$lib") bytes"
echo "controller code: $(( $(text "$out/c/run") - $(text "$out/c/empty") )) bytes of .text linked"
