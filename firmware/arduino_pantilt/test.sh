#!/usr/bin/env bash
# Firmware test suite: host unit tests of the core (shared vectors, PD,
# limits, watchdog, model-in-the-loop step), the real arduino-builder build
# (compiles, flash <= 50 %), the simavr harness build and a short sim smoke
# test. Last line: "firmware: N passed, M failed"; exit status 1 on failure.
set -uo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
BUILD="${PANTILT_BUILD_DIR:-$HERE/build}"
mkdir -p "$BUILD"
pass=0 fail=0
ok() { pass=$((pass + 1)); echo "ok   $*"; }
ko() { fail=$((fail + 1)); echo "FAIL $*"; }

# 1. host unit tests (core built with the strict flags the AVR build relies on)
if gcc -std=c99 -O1 -g -Wall -Wextra -Wpedantic -Wconversion -Werror -fsanitize=address,undefined \
     -c "$HERE/src/pantilt_core.c" -o "$BUILD/pantilt_core.host.o" &&
   gcc -std=gnu99 -O1 -g -Wall -Wextra -Werror -fsanitize=address,undefined \
     -I"$HERE/src" -I"$HERE/sim" -I"$HERE/test" \
     "$HERE/test/test_core.c" "$HERE/test/closed_loop.c" "$HERE/sim/motor_model.c" \
     "$BUILD/pantilt_core.host.o" -lm -o "$BUILD/test_core"; then
  out="$("$BUILD/test_core" "$HERE/test_vectors.txt" 2>"$BUILD/test_core.err")"
  rc=$?
  cat "$BUILD/test_core.err" >&2
  echo "$out"
  if [[ "$out" =~ core:\ ([0-9]+)\ passed,\ ([0-9]+)\ failed ]]; then
    pass=$((pass + BASH_REMATCH[1])); fail=$((fail + BASH_REMATCH[2]))
    [[ $rc -ne 0 && ${BASH_REMATCH[2]} -eq 0 ]] && ko "test_core exited $rc"
  else
    ko "test_core crashed (rc=$rc)"
  fi
else
  ko "host unit tests do not compile"
fi

# 2. the real sketch build
if line="$("$HERE/build.sh" --firmware-only | tail -n 1)" && [[ "$line" == flash_bytes=* ]]; then
  ok "sketch compiles for arduino:avr:uno ($line)"
  eval "$(echo "$line" | tr ' ' '\n' | grep -E '^(flash_bytes|ram_bytes)=')"
  if (( flash_bytes * 2 <= 32768 )); then ok "flash $flash_bytes B <= 50 % of 32 KB"; else ko "flash $flash_bytes B > 50 %"; fi
  # the rest of the 2 KB is stack; keep >= 25 % free for it
  if (( ram_bytes * 4 <= 2048 * 3 )); then ok "static RAM $ram_bytes B <= 75 %"; else ko "static RAM $ram_bytes B > 75 %"; fi
else
  ko "sketch does not compile"
fi

# 3. simavr harness: builds, boots the real .elf, answers a version query
ELF="$BUILD/ab/arduino_pantilt.ino.elf"
SIM="$BUILD/pantilt_sim"
if "$HERE/build.sh" --sim-only >/dev/null && [[ -x "$SIM" ]]; then
  ok "simavr harness builds"
  fifo="$BUILD/smoke.out"
  # Generous limits: on a loaded 2-core machine the harness can take seconds to start.
  "$SIM" --elf "$ELF" --rtf 1 --duration 60 >"$fifo" 2>"$BUILD/smoke.err" &
  simpid=$!
  for _ in $(seq 200); do [[ -s "$fifo" ]] && break; sleep 0.1; done
  pty="$(head -n 1 "$fifo" | sed -n 's/^PTY //p')"
  reply=""
  if [[ -n "$pty" && -e "$pty" ]]; then
    stty -F "$pty" raw -echo 115200 2>/dev/null
    exec 3<>"$pty"
    printf '$PTVER*45\r\n' >&3
    reply="$(timeout 10 grep -a -m 1 -o '\$PTVER,[^*]*\*[0-9A-F][0-9A-F]' <&3)"
    exec 3>&-
  fi
  kill "$simpid" 2>/dev/null; wait "$simpid" 2>/dev/null
  if [[ "$reply" == '$PTVER,1.0.0,1,1000,50*41' ]]; then ok "sim smoke: $pty answered $reply"; else ko "sim smoke: no version reply (pty='$pty' reply='$reply')"; fi
else
  ko "simavr harness does not build"
fi

echo "firmware: $pass passed, $fail failed"
[[ $fail -eq 0 ]]
