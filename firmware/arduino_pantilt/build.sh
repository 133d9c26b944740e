#!/usr/bin/env bash
# Build the pan-tilt firmware (arduino:avr:uno, Debian arduino-builder) and
# the simavr harness. Idempotent: each step is skipped when its outputs are
# newer than its inputs. Last stdout line:
#   flash_bytes=N flash_pct=P ram_bytes=M ram_pct=Q elf=PATH sim=PATH
# Usage: build.sh [--firmware-only|--sim-only] [--force]
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
BUILD="${PANTILT_BUILD_DIR:-$HERE/build}"
SKETCH_COPY="$BUILD/sketch/arduino_pantilt"   # arduino-builder must not see build/ inside the sketch
AB_OUT="$BUILD/ab"
ELF="$AB_OUT/arduino_pantilt.ino.elf"
SIM="$BUILD/pantilt_sim"
FLASH_TOTAL=32768   # ATmega328P flash (the bootloader's 512 B are not subtracted)
RAM_TOTAL=2048

do_fw=1 do_sim=1 force=0
for a in "$@"; do
  case "$a" in
    --firmware-only) do_sim=0 ;;
    --sim-only) do_fw=0 ;;
    --force) force=1 ;;
    *) echo "unknown option $a" >&2; exit 2 ;;
  esac
done

log() { echo "build: $*" >&2; }

# newer_than OUT IN...: true when OUT is missing or older than any IN
needs_build() {
  local out="$1"; shift
  [[ $force -eq 1 || ! -e "$out" ]] && return 0
  local f
  for f in "$@"; do [[ "$f" -nt "$out" ]] && return 0; done
  return 1
}

mkdir -p "$BUILD"

FW_SRC=("$HERE/arduino_pantilt.ino" "$HERE"/src/*.c "$HERE"/src/*.h)

if [[ $do_fw -eq 1 ]]; then
  if needs_build "$ELF" "${FW_SRC[@]}" "$HERE/build.sh"; then
    # mirror the sketch; cp -p keeps mtimes so arduino-builder's cache works
    mkdir -p "$SKETCH_COPY/src" "$AB_OUT" "$BUILD/tools"
    rm -f "$SKETCH_COPY"/src/* "$SKETCH_COPY"/*.ino
    cp -p "$HERE/arduino_pantilt.ino" "$SKETCH_COPY/"
    cp -p "$HERE"/src/*.c "$HERE"/src/*.h "$SKETCH_COPY/src/"
    log "arduino-builder (arduino:avr:uno)"
    if ! arduino-builder -compile \
        -hardware /usr/share/arduino-builder -hardware /usr/share/arduino/hardware \
        -tools "$BUILD/tools" -fqbn arduino:avr:uno -build-path "$AB_OUT" \
        -warnings all \
        -prefs=compiler.cpp.extra_flags=-DDECIMAL_DIG=__DECIMAL_DIG__ \
        "$SKETCH_COPY/arduino_pantilt.ino" >"$BUILD/arduino-builder.log" 2>&1; then
      cat "$BUILD/arduino-builder.log" >&2
      log "arduino-builder FAILED"
      exit 1
    fi
    touch "$ELF"
  else
    log "firmware up to date"
  fi
fi

if [[ $do_sim -eq 1 ]]; then
  SIM_SRC=("$HERE"/sim/*.c "$HERE"/sim/*.h "$HERE/src/pantilt_config.h")
  if needs_build "$SIM" "${SIM_SRC[@]}" "$HERE/build.sh"; then
    log "gcc pantilt_sim (libsimavr)"
    gcc -std=gnu99 -O2 -Wall -Wextra -o "$SIM" \
      "$HERE/sim/pantilt_sim.c" "$HERE/sim/motor_model.c" \
      -I"$HERE/sim" -I"$HERE/src" -I/usr/include/simavr -I/usr/include/simavr/parts \
      -lsimavr -lsimavrparts -lpthread -lutil -lm
  else
    log "sim harness up to date"
  fi
fi

if [[ -e "$ELF" ]]; then
  # flash = .text + .data (initialised data is stored in flash), RAM = .data + .bss
  read -r text data bss < <(avr-size -A "$ELF" | awk '$1==".text"{t=$2} $1==".data"{d=$2} $1==".bss"{b=$2} END{print t+0, d+0, b+0}')
  flash=$((text + data)); ram=$((data + bss))
  fpct=$(awk -v a="$flash" -v b=$FLASH_TOTAL 'BEGIN{printf "%.1f", 100*a/b}')
  rpct=$(awk -v a="$ram" -v b=$RAM_TOTAL 'BEGIN{printf "%.1f", 100*a/b}')
  echo "flash_bytes=$flash flash_pct=$fpct ram_bytes=$ram ram_pct=$rpct elf=$ELF sim=$SIM"
fi
