#!/usr/bin/env bash
# Downloads the official SAM 3 checkpoint (facebook/sam3, sam3.pt, several
# GB: detector and video tracker; vggt-slam reads the detector) to where
# vggt-slam looks for it:
#   ${VGGT_SLAM_HOME:-~/.cache/vggt-slam}/sam3.pt
#
# The model is GATED on Hugging Face: accept its licence at
# https://huggingface.co/facebook/sam3 with your account, create an access
# token (https://huggingface.co/settings/tokens, "read" is enough), then
#
#   HF_TOKEN=hf_... models/download_sam3.sh      download and verify
#   models/download_sam3.sh hf_...               the same, token as argument
#   SAM3_SHA256=<hex> HF_TOKEN=... models/download_sam3.sh   pin the checksum
#
# The token is sent to huggingface.co only and never written anywhere.
# Resumable (curl -C -), verified by SHA-256 before it is moved into place:
# $SAM3_SHA256, else the "sha256" of models/configs/sam3.json when set, else
# the SHA-256 that Hugging Face publishes for the file (its X-Linked-Etag
# header, the SHA-256 of a Git LFS file's content).
#
# Offline: fetch the URL below on a machine with internet access (logged in)
# and copy the file to the destination printed by this script.
set -euo pipefail

if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
  sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//'
  exit 0
fi

url="https://huggingface.co/facebook/sam3/resolve/main/sam3.pt"
dest_dir="${VGGT_SLAM_HOME:-$HOME/.cache/vggt-slam}"
dest="$dest_dir/sam3.pt"
part="$dest.part"
config="$(dirname "$0")/configs/sam3.json"
token="${1:-${HF_TOKEN:-}}"

if [[ -f "$dest" ]]; then
  echo "download_sam3: $dest already exists (delete it to download again)"
  exit 0
fi
if [[ -z "$token" ]]; then
  echo "download_sam3: facebook/sam3 is gated: pass your Hugging Face token" >&2
  echo "  (HF_TOKEN=hf_... $0, or $0 hf_...) after accepting the licence at" >&2
  echo "  https://huggingface.co/facebook/sam3; --help for details" >&2
  exit 1
fi
mkdir -p "$dest_dir"
auth=(-H "Authorization: Bearer $token")

expected="${SAM3_SHA256:-}"
if [[ -z "$expected" && -f "$config" ]]; then
  expected=$(sed -n 's/.*"sha256": *"\([0-9a-f]\{64\}\)".*/\1/p' "$config" | head -n 1)
fi
if [[ -z "$expected" ]]; then
  expected=$(curl -sSIL --fail "${auth[@]}" "$url" | tr -d '\r' |
    sed -n 's/^[Xx]-[Ll]inked-[Ee]tag: *"\{0,1\}\([0-9a-f]\{64\}\)"\{0,1\}$/\1/p' | tail -n 1) || true
fi
if [[ -z "$expected" ]]; then
  echo "download_sam3: cannot determine the expected SHA-256: offline, a" >&2
  echo "  wrong token, or the licence not accepted at" >&2
  echo "  https://huggingface.co/facebook/sam3. Fetch $url elsewhere and place" >&2
  echo "  it at $dest, or set SAM3_SHA256 and run this script again." >&2
  exit 1
fi

echo "download_sam3: $url -> $dest"
if ! curl -L --fail --retry 5 --retry-delay 5 -C - "${auth[@]}" -o "$part" "$url"; then
  echo "download_sam3: download failed (token and licence?); run the script" >&2
  echo "  again to resume, or fetch $url elsewhere and place it at $dest" >&2
  exit 1
fi

actual=$(sha256sum "$part" | cut -d' ' -f1)
if [[ "$actual" != "$expected" ]]; then
  echo "download_sam3: checksum mismatch for $part" >&2
  echo "  expected $expected" >&2
  echo "  got      $actual" >&2
  echo "  (delete $part to start over)" >&2
  exit 1
fi
mv "$part" "$dest"
echo "download_sam3: verified ($actual), saved $dest"
