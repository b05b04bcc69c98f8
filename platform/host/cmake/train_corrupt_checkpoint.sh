#!/bin/sh
# ctest: a damaged checkpoint is refused and left as it is.
#   train_corrupt_checkpoint.sh CCGE DIR
# Trains a short pendulum run, then for each damage (a flipped byte in the middle, a flipped
# byte in the magic, a truncated file): `ccge train --resume` and `ccge export` must fail, and
# the checkpoint, eval.csv and episodes.csv must be byte for byte what they were.
set -u
ccge=$1
dir=$2
rm -rf "$dir"
"$ccge" train --task pendulum --algo sac --steps 400 --eval-every 200 --eval-episodes 2 \
  --no-replay-in-checkpoint --out "$dir" >/dev/null || { echo "training run failed"; exit 1; }
ckpt=$dir/checkpoint.bin
cp "$ckpt" "$dir/good.bin"
size=$(wc -c <"$ckpt")

flip() {  # flip(offset): xor one byte with 0x5a
  b=$(od -An -tu1 -j"$1" -N1 "$ckpt" | tr -d ' ')
  printf "$(printf '\\%03o' $((b ^ 90)))" | dd of="$ckpt" bs=1 seek="$1" conv=notrunc status=none
}

check() {  # check(what): resume and export must fail, nothing may change
  before=$(cat "$ckpt" "$dir/eval.csv" "$dir/episodes.csv" | sha256sum)
  if "$ccge" train --resume "$dir" --steps 800 >"$dir/out.txt" 2>&1; then
    echo "FAIL ($1): resume accepted a damaged checkpoint"; cat "$dir/out.txt"; exit 1
  fi
  grep -q "refusing checkpoint" "$dir/out.txt" || { echo "FAIL ($1): no clear message"; cat "$dir/out.txt"; exit 1; }
  if "$ccge" export --checkpoint "$ckpt" --out "$dir/export" >/dev/null 2>&1; then
    echo "FAIL ($1): export accepted a damaged checkpoint"; exit 1
  fi
  after=$(cat "$ckpt" "$dir/eval.csv" "$dir/episodes.csv" | sha256sum)
  [ "$before" = "$after" ] || { echo "FAIL ($1): files changed"; exit 1; }
  echo "ok ($1): $(grep refusing "$dir/out.txt")"
  cp "$dir/good.bin" "$ckpt"
}

flip $((size / 2)); check "byte flipped in the middle"
flip 2; check "byte flipped in the magic"
flip $((size - 1)); check "byte flipped in the CRC"
head -c $((size - 100)) "$dir/good.bin" >"$ckpt"; check "truncated"
# The undamaged file still resumes.
"$ccge" train --resume "$dir" --steps 800 >/dev/null 2>&1 || { echo "FAIL: good checkpoint refused"; exit 1; }
echo "corrupt checkpoint: PASS"
