#include "vggt_slam/io/torch_checkpoint.h"

#include <gtest/gtest.h>
#include <zip.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <set>

#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

std::string ReadBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Emits pickle opcodes (protocol 2), as torch.save writes them.
class PickleBuilder {
 public:
  PickleBuilder() { raw("\x80\x02"); }
  PickleBuilder& raw(const std::string& bytes) {
    out_ += bytes;
    return *this;
  }
  PickleBuilder& op(char code) { return raw(std::string(1, code)); }
  PickleBuilder& str(const std::string& text) {
    op('X');
    Little(text.size(), 4);
    return raw(text);
  }
  PickleBuilder& integer(int32_t value) {
    op('J');
    Little(static_cast<uint32_t>(value), 4);
    return *this;
  }
  PickleBuilder& global(const std::string& module, const std::string& name) {
    return op('c').raw(module + "\n" + name + "\n");
  }
  PickleBuilder& ints(const std::vector<int>& values) {
    op('(');
    for (int value : values) integer(value);
    return op('t');
  }
  // _rebuild_tensor_v2(storage, offset, size, stride, False, OrderedDict())
  PickleBuilder& tensor(const std::string& key,
                        int numel,
                        int offset,
                        const std::vector<int>& sizes,
                        const std::vector<int>& strides,
                        const std::string& storage_type = "FloatStorage") {
    global("torch._utils", "_rebuild_tensor_v2").op('(');
    op('(').str("storage").global("torch", storage_type).str(key).str("cpu");
    integer(numel).op('t').op('Q');
    integer(offset).ints(sizes).ints(strides).raw("\x89");
    global("collections", "OrderedDict").op(')').op('R');
    return op('t').op('R');
  }
  PickleBuilder& put(uint8_t index) {
    return op('q').raw(std::string(1, static_cast<char>(index)));
  }
  PickleBuilder& get(uint8_t index) {
    return op('h').raw(std::string(1, static_cast<char>(index)));
  }
  std::string unfinished() const { return out_; }
  std::string done() const { return out_ + "."; }

 private:
  void Little(uint64_t value, int bytes) {
    for (int i = 0; i < bytes; ++i) out_ += static_cast<char>(value >> (8 * i));
  }
  std::string out_;
};

std::string FloatBytes(const std::vector<float>& values) {
  std::string bytes(values.size() * sizeof(float), '\0');
  std::memcpy(bytes.data(), values.data(), bytes.size());
  return bytes;
}

std::vector<float> Floats(const TensorView& view) {
  std::vector<float> values(view.num_bytes / sizeof(float));
  std::memcpy(values.data(), view.data, view.num_bytes);
  return values;
}

// A record reader over a map, refusing a wrong size like the zip reader.
TorchCheckpoint::RecordReader Records(
    std::map<std::string, std::string> records) {
  return [records](const std::string& key, uint64_t num_bytes) {
    const auto it = records.find(key);
    if (it == records.end() || it->second.size() != num_bytes) {
      throw InputError("record " + key + " missing or of the wrong size");
    }
    return it->second;
  };
}

// Writes a stored (uncompressed) zip with the given entries, as torch does.
std::string MakeZip(
    const std::vector<std::pair<std::string, std::string>>& entries) {
  const auto path = testing::MakeTempDir("torch_zip") / "archive.pt";
  int error = 0;
  zip_t* archive = zip_open(path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &error);
  EXPECT_NE(archive, nullptr);
  for (const auto& [name, bytes] : entries) {
    zip_source_t* source =
        zip_source_buffer(archive, bytes.data(), bytes.size(), 0);
    const zip_int64_t index =
        zip_file_add(archive, name.c_str(), source, ZIP_FL_OVERWRITE);
    EXPECT_GE(index, 0);
    zip_set_file_compression(archive, index, ZIP_CM_STORE, 0);
  }
  EXPECT_EQ(zip_close(archive), 0);
  return ReadBytes(path);
}

void ExpectRejected(const std::function<void()>& load,
                    std::initializer_list<const char*> parts) {
  try {
    load();
    ADD_FAILURE() << "accepted a malformed checkpoint";
  } catch (const InputError& error) {
    const std::string message = error.what();
    for (const char* part : parts) {
      EXPECT_NE(message.find(part), std::string::npos)
          << "'" << part << "' not in: " << message;
    }
  }
}

void ExpectPickleRejected(const std::string& pickle,
                          std::initializer_list<const char*> parts) {
  ExpectRejected(
      [&] {
        TorchCheckpoint::FromPickle(
            pickle, Records({{"0", FloatBytes({1, 2, 3, 4})}}), "bad.pt");
      },
      parts);
}

void ExpectSameAsSafetensors(const TorchCheckpoint& checkpoint) {
  const auto reference = SafetensorsFile::Open(
      testing::SharedPath("fixtures/salad/salad_vpr_tiny.weights.safetensors"));
  EXPECT_EQ(std::set<std::string>(checkpoint.names().begin(),
                                  checkpoint.names().end()),
            std::set<std::string>(reference->names().begin(),
                                  reference->names().end()));
  for (const std::string& name : reference->names()) {
    ASSERT_TRUE(checkpoint.Contains(name)) << name;
    const TensorView& got = checkpoint.Get(name);
    const TensorView& want = reference->Get(name);
    EXPECT_EQ(got.dtype, want.dtype) << name;
    EXPECT_EQ(got.shape, want.shape) << name;
    ASSERT_EQ(got.num_bytes, want.num_bytes) << name;
    EXPECT_EQ(std::memcmp(got.data, want.data, got.num_bytes), 0) << name;
  }
}

TEST(TorchCheckpointFixtures, PlainStateDictIsBitIdenticalToSafetensors) {
  const auto checkpoint = TorchCheckpoint::Open(
      testing::SharedPath("fixtures/salad/salad_vpr_tiny.pt"));
  EXPECT_EQ(checkpoint->names().size(), 76u);
  EXPECT_FALSE(checkpoint->used_state_dict_entry());
  EXPECT_TRUE(checkpoint->skipped().empty());
  // state_dict() order: the backbone's first parameter comes first.
  EXPECT_EQ(checkpoint->names().front(), "backbone.model.cls_token");
  EXPECT_TRUE(checkpoint->Get("aggregator.dust_bin").shape.empty());
  ExpectSameAsSafetensors(*checkpoint);
}

TEST(TorchCheckpointFixtures, LightningCheckpointUsesItsStateDict) {
  const auto checkpoint = TorchCheckpoint::Open(
      testing::SharedPath("fixtures/salad/salad_vpr_tiny.ckpt"));
  EXPECT_TRUE(checkpoint->used_state_dict_entry());
  EXPECT_TRUE(checkpoint->skipped().empty());
  ExpectSameAsSafetensors(*checkpoint);
}

TEST(TorchCheckpointFixtures, OpenTensorFilePicksTheFormatByContent) {
  const auto pt =
      OpenTensorFile(testing::SharedPath("fixtures/salad/salad_vpr_tiny.ckpt"));
  EXPECT_NE(dynamic_cast<const TorchCheckpoint*>(pt.get()), nullptr);
  const auto st = OpenTensorFile(
      testing::SharedPath("fixtures/salad/salad_vpr_tiny.weights.safetensors"));
  EXPECT_NE(dynamic_cast<const SafetensorsFile*>(st.get()), nullptr);
  EXPECT_EQ(pt->names().size(), st->names().size());
}

TEST(TorchCheckpoint, ReadsAHandMadeArchive) {
  const std::string pickle = PickleBuilder()
                                 .op('}')
                                 .str("w")
                                 .tensor("0", 4, 0, {2, 2}, {2, 1})
                                 .op('s')
                                 .done();
  const std::string zip = MakeZip({{"model/data.pkl", pickle},
                                   {"model/data/0", FloatBytes({1, 2, 3, 4})},
                                   {"model/version", "3\n"},
                                   {"model/byteorder", "little"}});
  const auto checkpoint = TorchCheckpoint::FromBuffer(zip, "hand.pt");
  const TensorView& w = checkpoint->Get("w");
  EXPECT_EQ(w.shape, (std::vector<int64_t>{2, 2}));
  EXPECT_EQ(Floats(w), (std::vector<float>{1, 2, 3, 4}));
}

// torch.save of a complex64 buffer (SAM 3's RoPE tables): the storage is
// read as (real, imaginary) float pairs; loaders that need no such tensor
// skip it instead of failing on the whole file.
TEST(TorchCheckpoint, ComplexFloatStorageIsReadAsFloatPairs) {
  const std::string pickle =
      PickleBuilder()
          .op('}')
          .str("freqs_cis")
          .tensor("0", 2, 0, {2}, {1}, "ComplexFloatStorage")
          .op('s')
          .done();
  const auto checkpoint = TorchCheckpoint::FromPickle(
      pickle, Records({{"0", FloatBytes({1, -2, 3, -4})}}), "rope.pt");
  const TensorView& view = checkpoint->Get("freqs_cis");
  EXPECT_EQ(view.dtype, DType::kC64);
  EXPECT_EQ(view.shape, (std::vector<int64_t>{2}));
  ASSERT_EQ(view.num_bytes, 16u);
  std::vector<float> values(4);
  std::memcpy(values.data(), view.data, view.num_bytes);
  EXPECT_EQ(values, (std::vector<float>{1, -2, 3, -4}));
}

// libtorch's C++ pickle_save tags typed containers:
// restore_type_tag({"w": tensor}, "Dict(str, Tensor)") is the dict.
TEST(TorchCheckpoint, TypeTaggedDictOfCppSavesIsTheDict) {
  const std::string pickle =
      PickleBuilder()
          .global("torch.jit._pickle", "restore_type_tag")
          .op('(')
          .op('}')
          .str("w")
          .tensor("0", 2, 0, {2}, {1})
          .op('s')
          .str("Dict(str, Tensor)")
          .op('t')
          .op('R')
          .done();
  const auto checkpoint = TorchCheckpoint::FromPickle(
      pickle, Records({{"0", FloatBytes({5, 6})}}), "cpp.pt");
  EXPECT_EQ(Floats(checkpoint->Get("w")), (std::vector<float>{5, 6}));
}

TEST(TorchCheckpoint, StridedTensorsBecomeContiguousCopies) {
  // A 3x2 view with strides (1, 3) of a 6-element storage: the transpose of
  // the row-major 2x3 matrix [[0,1,2],[3,4,5]].
  const std::string pickle = PickleBuilder()
                                 .op('}')
                                 .str("t")
                                 .tensor("0", 6, 0, {3, 2}, {1, 3})
                                 .op('s')
                                 .done();
  const auto checkpoint = TorchCheckpoint::FromPickle(
      pickle, Records({{"0", FloatBytes({0, 1, 2, 3, 4, 5})}}), "t.pt");
  EXPECT_EQ(Floats(checkpoint->Get("t")),
            (std::vector<float>{0, 3, 1, 4, 2, 5}));
}

TEST(TorchCheckpoint, SharedStorageWithOffsetsAndNestedDicts) {
  // {"state_dict": {"a": {"x": s[1:3], "n": 7}, "b": s[0]}, "epoch": 3}
  const std::string pickle = PickleBuilder()
                                 .op('}')
                                 .str("state_dict")
                                 .op('}')
                                 .str("a")
                                 .op('}')
                                 .str("x")
                                 .tensor("0", 4, 1, {2}, {1})
                                 .op('s')
                                 .str("n")
                                 .integer(7)
                                 .op('s')
                                 .op('s')  // state_dict["a"]
                                 .str("b")
                                 .tensor("0", 4, 0, {}, {})
                                 .op('s')
                                 .op('s')  // root["state_dict"]
                                 .str("epoch")
                                 .integer(3)
                                 .op('s')
                                 .done();
  const auto checkpoint = TorchCheckpoint::FromPickle(
      pickle, Records({{"0", FloatBytes({10, 11, 12, 13})}}), "n.ckpt");
  EXPECT_TRUE(checkpoint->used_state_dict_entry());
  EXPECT_EQ(checkpoint->names(), (std::vector<std::string>{"a.x", "b"}));
  EXPECT_EQ(Floats(checkpoint->Get("a.x")), (std::vector<float>{11, 12}));
  EXPECT_EQ(Floats(checkpoint->Get("b")), (std::vector<float>{10}));
  EXPECT_EQ(checkpoint->skipped(), (std::vector<std::string>{"a.n (int)"}));
  EXPECT_THROW(checkpoint->Get("epoch"), InputError);
}

TEST(TorchCheckpointHostile, ArbitraryGlobalIsAnInertPlaceholder) {
  const auto dir = testing::MakeTempDir("torch_pwned");
  const auto marker = dir / "pwned";
  // {"w": tensor, "evil": os.system("touch marker"),
  //  "also": posix.system via STACK_GLOBAL, called, then BUILD on it}
  const std::string pickle = PickleBuilder()
                                 .op('}')
                                 .op('(')
                                 .str("w")
                                 .tensor("0", 4, 0, {4}, {1})
                                 .str("evil")
                                 .global("os", "system")
                                 .str("touch " + marker.string())
                                 .raw("\x85")
                                 .op('R')
                                 .str("also")
                                 .str("posix")
                                 .str("system")
                                 .raw("\x93")
                                 .str("touch " + marker.string())
                                 .raw("\x85")
                                 .op('R')
                                 .op('}')
                                 .op('b')
                                 .op('u')
                                 .done();
  const std::string zip =
      MakeZip({{"archive/data.pkl", pickle},
               {"archive/data/0", FloatBytes({1, 2, 3, 4})}});
  const auto checkpoint = TorchCheckpoint::FromBuffer(zip, "evil.pt");
  EXPECT_EQ(checkpoint->names(), (std::vector<std::string>{"w"}));
  EXPECT_EQ(checkpoint->skipped(),
            (std::vector<std::string>{"evil (object made by os.system)",
                                      "also (object made by posix.system)"}));
  EXPECT_FALSE(std::filesystem::exists(marker));
}

TEST(TorchCheckpointHostile, PlaceholderAtTheTopIsRefused) {
  const std::string pickle = PickleBuilder()
                                 .global("builtins", "eval")
                                 .str("__import__('os').system('true')")
                                 .raw("\x85")
                                 .op('R')
                                 .done();
  ExpectPickleRejected(pickle, {"bad.pt", "builtins.eval", "not a dict"});
}

TEST(TorchCheckpointHostile, TruncatedZip) {
  const std::string bytes =
      ReadBytes(testing::SharedPath("fixtures/salad/salad_vpr_tiny.pt"));
  ExpectRejected(
      [&] {
        TorchCheckpoint::FromBuffer(bytes.substr(0, bytes.size() / 2),
                                    "cut.pt");
      },
      {"cut.pt", "not a readable zip archive"});
}

TEST(TorchCheckpointHostile, BadCrc) {
  // Flip one byte inside the data of aggregator.dust_bin's storage, found by
  // its bytes, which the safetensors file gives independently of the zip.
  std::string bytes =
      ReadBytes(testing::SharedPath("fixtures/salad/salad_vpr_tiny.pt"));
  const auto reference = SafetensorsFile::Open(
      testing::SharedPath("fixtures/salad/salad_vpr_tiny.weights.safetensors"));
  const TensorView& weight =
      reference->Get("aggregator.token_features.2.weight");
  const std::string needle(reinterpret_cast<const char*>(weight.data), 64);
  const size_t at = bytes.find(needle);
  ASSERT_NE(at, std::string::npos);
  bytes[at + 10] ^= 0x01;
  ExpectRejected([&] { TorchCheckpoint::FromBuffer(bytes, "crc.pt"); },
                 {"crc.pt", "damaged", "CRC"});
}

TEST(TorchCheckpointHostile, LegacyFormatGetsAHint) {
  ExpectRejected(
      [&] { TorchCheckpoint::FromBuffer(PickleBuilder().done(), "old.pt"); },
      {"old.pt", "legacy torch.save format"});
}

TEST(TorchCheckpointHostile, UnknownOpcode) {
  // INT (text protocol 0) is not among the opcodes torch.save emits.
  ExpectPickleRejected(PickleBuilder().raw("I42\n").done(),
                       {"bad.pt",
                        "byte 2",
                        "unknown or unsupported pickle "
                        "opcode 0x49"});
}

TEST(TorchCheckpointHostile, PickleWithoutStop) {
  ExpectPickleRejected(PickleBuilder().op('}').unfinished(),
                       {"ends before STOP"});
}

TEST(TorchCheckpointHostile, RecursionBombOfNestedDicts) {
  // {"a": {"a": {"a": ...}}}, 100000 levels deep.
  PickleBuilder pickle;
  pickle.op('}');
  for (int i = 0; i < 100000; ++i) pickle.str("a").op('}');
  for (int i = 0; i < 100000; ++i) pickle.op('s');
  ExpectPickleRejected(pickle.done(), {"nested deeper than 32"});
}

TEST(TorchCheckpointHostile, ExponentialSharedDicts) {
  // d_k = {"a": d_{k-1}, "b": d_{k-1}} through the memo: 2^30 paths.
  PickleBuilder pickle;
  pickle.op('}').put(0).op('0');
  for (int k = 1; k <= 30; ++k) {
    pickle.op('}').op('(').str("a").get(k - 1).str("b").get(k - 1);
    pickle.op('u').put(k);
    if (k < 30) pickle.op('0');  // POP: the memo keeps it
  }
  ExpectPickleRejected(pickle.done(), {"more than"});
}

TEST(TorchCheckpointHostile, MarkBomb) {
  ExpectPickleRejected(PickleBuilder().raw(std::string(100000, '(')).done(),
                       {"too many nested MARKs"});
}

TEST(TorchCheckpointHostile, StackUnderflowAcrossAMark) {
  ExpectPickleRejected(PickleBuilder().op('}').op('(').op('s').done(),
                       {"stack underflow"});
}

TEST(TorchCheckpointHostile, StorageOffsetOutOfRange) {
  const std::string pickle = PickleBuilder()
                                 .op('}')
                                 .str("w")
                                 .tensor("0", 4, 3, {2}, {1})
                                 .op('s')
                                 .done();
  ExpectPickleRejected(pickle, {"tensor 'w'", "storage offset 3", "element 4"});
}

TEST(TorchCheckpointHostile, StrideOutOfRange) {
  const std::string pickle = PickleBuilder()
                                 .op('}')
                                 .str("w")
                                 .tensor("0", 4, 0, {2, 2}, {3, 1})
                                 .op('s')
                                 .done();
  ExpectPickleRejected(pickle, {"tensor 'w'", "element 4"});
}

TEST(TorchCheckpointHostile, ExpandedStrideIsRefused) {
  const std::string pickle = PickleBuilder()
                                 .op('}')
                                 .str("w")
                                 .tensor("0", 4, 0, {1000000, 4}, {0, 1})
                                 .op('s')
                                 .done();
  ExpectPickleRejected(pickle, {"tensor 'w'", "overlapping strides"});
}

TEST(TorchCheckpointHostile, StorageRecordOfTheWrongSize) {
  const std::string pickle = PickleBuilder()
                                 .op('}')
                                 .str("w")
                                 .tensor("0", 8, 0, {8}, {1})
                                 .op('s')
                                 .done();
  const std::string zip =
      MakeZip({{"archive/data.pkl", pickle},
               {"archive/data/0", FloatBytes({1, 2, 3, 4})}});
  ExpectRejected([&] { TorchCheckpoint::FromBuffer(zip, "short.pt"); },
                 {"short.pt", "data/0 has 16 bytes", "declares 32"});
}

TEST(TorchCheckpointHostile, MissingStorageRecord) {
  const std::string pickle = PickleBuilder()
                                 .op('}')
                                 .str("w")
                                 .tensor("7", 4, 0, {4}, {1})
                                 .op('s')
                                 .done();
  const std::string zip = MakeZip({{"archive/data.pkl", pickle}});
  ExpectRejected([&] { TorchCheckpoint::FromBuffer(zip, "gone.pt"); },
                 {"gone.pt", "no record archive/data/7"});
}

TEST(TorchCheckpointHostile, UnknownStorageType) {
  const std::string pickle = PickleBuilder()
                                 .op('}')
                                 .str("w")
                                 .tensor("0", 4, 0, {4}, {1}, "QInt8Storage")
                                 .op('s')
                                 .done();
  ExpectPickleRejected(pickle, {"unsupported storage type torch.QInt8Storage"});
}

TEST(TorchCheckpointHostile, BigEndianArchive) {
  const std::string zip =
      MakeZip({{"archive/data.pkl", PickleBuilder().op('}').done()},
               {"archive/byteorder", "big"}});
  ExpectRejected([&] { TorchCheckpoint::FromBuffer(zip, "be.pt"); },
                 {"be.pt", "little-endian"});
}

}  // namespace
}  // namespace vggt_slam
