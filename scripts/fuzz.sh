#!/usr/bin/env bash
# Builds the libFuzzer targets of the tensor-file readers with clang, ASan and
# UBSan into build-fuzz/, makes seed corpora from the shared fixtures and runs
# each fuzzer for FUZZ_SECONDS (default 600). Needs the Debian packages clang
# and libclang-rt-14-dev, and python3 for the seeds.
#   scripts/fuzz.sh                      both targets, 10 minutes each
#   FUZZ_SECONDS=60 scripts/fuzz.sh torch_checkpoint
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build-fuzz}
SHARED_DIR=${VGGT_SLAM_SHARED_DIR:-../shared}
FUZZ_SECONDS=${FUZZ_SECONDS:-600}
if (($#)); then targets=("$@"); else targets=(safetensors torch_checkpoint); fi

command -v clang++ > /dev/null || { echo "fuzz: clang++ missing (apt-get install clang libclang-rt-14-dev)" >&2; exit 1; }
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
  -DVGGT_SLAM_BUILD_FUZZERS=ON -DVGGT_SLAM_SANITIZE=ON \
  -DVGGT_SLAM_BUILD_TESTS=OFF -DVGGT_SLAM_BUILD_BENCHMARKS=OFF > /dev/null
for target in "${targets[@]}"; do
  cmake --build "$BUILD_DIR" -j"${JOBS:-2}" --target "io_${target}_fuzz"
done

# Seeds: each fixture safetensors file cut to 4 KiB and re-packed with its
# three smallest tensors; the data.pkl of both SALAD checkpoints; small
# torch-style pickles and zips written by the standard pickler.
python3 - "$SHARED_DIR/fixtures" "$BUILD_DIR/corpus" <<'EOF'
import collections, glob, io, json, os, pickle, struct, sys, types, zipfile
fixtures, corpus = sys.argv[1], sys.argv[2]
seeds = os.path.join(corpus, "safetensors_seed")
os.makedirs(seeds, exist_ok=True)
for path in sorted(glob.glob(os.path.join(fixtures, "*", "*.safetensors"))):
    data = open(path, "rb").read()
    base = os.path.join(seeds, os.path.basename(path))
    open(base + ".trunc", "wb").write(data[:4096])
    n = struct.unpack("<Q", data[:8])[0]
    header = json.loads(data[8:8 + n])
    metadata = header.pop("__metadata__", None)
    smallest = sorted(header.items(), key=lambda kv: kv[1]["data_offsets"][1] - kv[1]["data_offsets"][0])[:3]
    packed, block = ({"__metadata__": metadata} if metadata else {}), b""
    for name, info in smallest:
        begin, end = info["data_offsets"]
        chunk = data[8 + n + begin:8 + n + end]
        packed[name] = {"dtype": info["dtype"], "shape": info["shape"],
                        "data_offsets": [len(block), len(block) + len(chunk)]}
        block += chunk
    text = json.dumps(packed).encode()
    text += b" " * (-len(text) % 8)
    if len(text) + len(block) < 16384:
        open(base + ".small", "wb").write(struct.pack("<Q", len(text)) + text + block)

seeds = os.path.join(corpus, "torch_checkpoint_seed")
os.makedirs(seeds, exist_ok=True)
for path in glob.glob(os.path.join(fixtures, "salad", "*.pt")) + glob.glob(os.path.join(fixtures, "salad", "*.ckpt")):
    archive = zipfile.ZipFile(path)
    name = next(n for n in archive.namelist() if n.endswith("/data.pkl"))
    open(os.path.join(seeds, os.path.basename(path) + ".data.pkl"), "wb").write(archive.read(name))
# Stand-ins for the torch globals, so that the standard pickler emits the
# same GLOBAL/REDUCE/BINPERSID opcodes as torch.save.
torch, utils = types.ModuleType("torch"), types.ModuleType("torch._utils")
sys.modules.update({"torch": torch, "torch._utils": utils})
class FloatStorage: pass
FloatStorage.__module__ = "torch"; torch.FloatStorage = FloatStorage
def _rebuild_tensor_v2(*args): pass
_rebuild_tensor_v2.__module__ = "torch._utils"; utils._rebuild_tensor_v2 = _rebuild_tensor_v2
class Storage:
    def __init__(self, key, numel): self.key, self.numel = key, numel
class Tensor:
    def __init__(self, *geometry): self.args = geometry + (False, collections.OrderedDict())
    def __reduce__(self): return (_rebuild_tensor_v2, self.args)
class Pickler(pickle.Pickler):
    def persistent_id(self, obj):
        return ("storage", FloatStorage, obj.key, "cpu", obj.numel) if isinstance(obj, Storage) else None
def dump(obj):
    out = io.BytesIO(); Pickler(out, protocol=2).dump(obj); return out.getvalue()
storage = Storage("0", 6)
state = collections.OrderedDict([("a.weight", Tensor(storage, 0, (2, 3), (3, 1))),
                                 ("a.bias", Tensor(storage, 1, (2,), (1,))),
                                 ("t", Tensor(storage, 0, (3, 2), (1, 3))),
                                 ("s", Tensor(storage, 5, (), ()))])
for label, obj in [("tiny", state), ("tiny_ckpt", {"epoch": 3, "state_dict": state,
                                                  "hyper_parameters": {"lr": 0.03, "flag": True}})]:
    pkl = dump(obj)
    open(os.path.join(seeds, label + ".pkl"), "wb").write(pkl)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as archive:
        archive.writestr("archive/data.pkl", pkl)
        archive.writestr("archive/data/0", struct.pack("<6f", *range(6)))
        archive.writestr("archive/version", "3\n")
        archive.writestr("archive/byteorder", "little")
    open(os.path.join(seeds, label + ".zip"), "wb").write(out.getvalue())
EOF

for target in "${targets[@]}"; do
  corpus="$BUILD_DIR/corpus/$target"
  artifacts="$BUILD_DIR/artifacts_$target/"
  mkdir -p "$corpus" "$artifacts"
  echo "fuzz: io_${target}_fuzz for ${FUZZ_SECONDS}s, log $BUILD_DIR/${target}_fuzz.log"
  "$BUILD_DIR/src/io/io_${target}_fuzz" -max_total_time="$FUZZ_SECONDS" -max_len=16384 \
    -rss_limit_mb=2048 -dict="src/io/${target}_fuzz.dict" -print_final_stats=1 \
    -artifact_prefix="$artifacts" "$corpus" "$BUILD_DIR/corpus/${target}_seed" \
    > "$BUILD_DIR/${target}_fuzz.log" 2>&1 || { tail -40 "$BUILD_DIR/${target}_fuzz.log"; exit 1; }
  grep -E "^Done|number_of_executed_units" "$BUILD_DIR/${target}_fuzz.log"
done
