#!/usr/bin/env bash
# Installs Debian's clang and its compiler runtime (libFuzzer, the address and undefined-behaviour
# sanitizers) for the fuzz harnesses (fuzz/, scripts/fuzz.sh), only when missing. CI runs as root.
set -euo pipefail
if command -v clang++ >/dev/null 2>&1; then
  probe=$(mktemp -d)
  printf 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }\n' > "$probe/p.cpp"
  if clang++ -fsanitize=fuzzer,address,undefined "$probe/p.cpp" -o "$probe/p" 2>/dev/null; then rm -rf "$probe"; exit 0; fi
  rm -rf "$probe"
fi
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
echo "install-fuzz: installing clang and libclang-rt-dev (libFuzzer and the sanitizer runtimes)"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends clang libclang-rt-dev >/dev/null
