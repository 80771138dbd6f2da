#!/usr/bin/env bash
# Downloads the official VGGT-1B checkpoint (facebook/VGGT-1B,
# model.safetensors, about 5 GB) to where vggt-slam looks for it:
#   ${VGGT_SLAM_HOME:-~/.cache/vggt-slam}/vggt-1b.safetensors
# Resumable (curl -C -), verified by SHA-256 before it is moved into place.
#
#   models/download_vggt.sh              download and verify
#   VGGT_SHA256=<hex> models/download_vggt.sh   pin the expected checksum
#
# The expected checksum is, in this order: $VGGT_SHA256, the "sha256" of
# models/configs/vggt-1b.json when set, else the SHA-256 that Hugging Face
# publishes for the file (its X-Linked-Etag header; for files stored with Git
# LFS that header is the SHA-256 of the content).
#
# Offline: fetch the URL below on a machine with internet access and copy the
# file to the destination printed by this script.
set -euo pipefail

url="https://huggingface.co/facebook/VGGT-1B/resolve/main/model.safetensors"
dest_dir="${VGGT_SLAM_HOME:-$HOME/.cache/vggt-slam}"
dest="$dest_dir/vggt-1b.safetensors"
part="$dest.part"
config="$(dirname "$0")/configs/vggt-1b.json"

if [[ -f "$dest" ]]; then
  echo "download_vggt: $dest already exists (delete it to download again)"
  exit 0
fi
mkdir -p "$dest_dir"

expected="${VGGT_SHA256:-}"
if [[ -z "$expected" && -f "$config" ]]; then
  expected=$(sed -n 's/.*"sha256": *"\([0-9a-f]\{64\}\)".*/\1/p' "$config" | head -n 1)
fi
if [[ -z "$expected" ]]; then
  expected=$(curl -sSIL --fail "$url" | tr -d '\r' |
    sed -n 's/^[Xx]-[Ll]inked-[Ee]tag: *"\{0,1\}\([0-9a-f]\{64\}\)"\{0,1\}$/\1/p' | tail -n 1) || true
fi
if [[ -z "$expected" ]]; then
  echo "download_vggt: cannot determine the expected SHA-256 (offline?)." >&2
  echo "  Fetch $url elsewhere and place it at $dest," >&2
  echo "  or set VGGT_SHA256 to the checksum and run this script again." >&2
  exit 1
fi

echo "download_vggt: $url -> $dest"
if ! curl -L --fail --retry 5 --retry-delay 5 -C - -o "$part" "$url"; then
  echo "download_vggt: download failed; run the script again to resume," >&2
  echo "  or fetch $url elsewhere and place it at $dest" >&2
  exit 1
fi

actual=$(sha256sum "$part" | cut -d' ' -f1)
if [[ "$actual" != "$expected" ]]; then
  echo "download_vggt: checksum mismatch for $part" >&2
  echo "  expected $expected" >&2
  echo "  got      $actual" >&2
  echo "  (delete $part to start over)" >&2
  exit 1
fi
mv "$part" "$dest"
echo "download_vggt: verified ($actual), saved $dest"
