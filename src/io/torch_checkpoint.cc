#include "vggt_slam/io/torch_checkpoint.h"

#include <array>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <string_view>
#include <unordered_map>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

// Bounds on what a pickle may build. A real state_dict pickle stays far
// below every one of them.
constexpr size_t kMaxValues = size_t{1} << 20;
constexpr size_t kMaxStack = size_t{1} << 20;
constexpr size_t kMaxMarks = 4096;
constexpr size_t kMaxMemo = size_t{1} << 20;
constexpr size_t kMaxRank = 64;
constexpr int kMaxCallDepth = 8;
// Nesting of dicts inside the state dict, and dict entries visited while
// flattening it (shared sub-dicts would otherwise make that exponential).
constexpr int kMaxDictDepth = 32;
constexpr size_t kMaxVisits = size_t{1} << 22;

// torch.*Storage classes and the dtype of their elements.
constexpr std::array<std::pair<std::string_view, DType>, 11> kStorageTypes = {{
    {"DoubleStorage", DType::kF64},
    {"FloatStorage", DType::kF32},
    {"HalfStorage", DType::kF16},
    {"BFloat16Storage", DType::kBF16},
    {"LongStorage", DType::kI64},
    {"IntStorage", DType::kI32},
    {"ShortStorage", DType::kI16},
    {"CharStorage", DType::kI8},
    {"ByteStorage", DType::kU8},
    {"BoolStorage", DType::kBool},
    {"ComplexFloatStorage", DType::kC64},
}};

enum class Kind {
  kNone,
  kBool,
  kInt,
  kFloat,
  kString,
  kBytes,
  kTuple,
  kList,
  kDict,
  kGlobal,   // a module.name reference, never resolved to code
  kObject,   // inert placeholder for anything the reader does not model
  kStorage,  // a persistent-id storage reference
  kTensor,
};

const char* KindName(Kind kind) {
  switch (kind) {
    case Kind::kNone:
      return "None";
    case Kind::kBool:
      return "bool";
    case Kind::kInt:
      return "int";
    case Kind::kFloat:
      return "float";
    case Kind::kString:
      return "str";
    case Kind::kBytes:
      return "bytes";
    case Kind::kTuple:
      return "tuple";
    case Kind::kList:
      return "list";
    case Kind::kDict:
      return "dict";
    case Kind::kGlobal:
      return "global";
    case Kind::kObject:
      return "object";
    case Kind::kStorage:
      return "storage";
    case Kind::kTensor:
      return "tensor";
  }
  return "?";
}

struct Value {
  Kind kind = Kind::kNone;
  int64_t integer = 0;  // kBool, kInt
  double real = 0;      // kFloat
  // kString, kBytes; "module.name" for kGlobal; for kObject, what made it.
  std::string text;
  std::vector<Value*> items;                       // kTuple, kList
  std::vector<std::pair<Value*, Value*>> entries;  // kDict, in order
  // kStorage
  DType dtype = DType::kF32;
  std::string key;
  int64_t numel = 0;
  // kTensor: a view of `storage`
  const Value* storage = nullptr;
  int64_t offset = 0;
  std::vector<int64_t> sizes;
  std::vector<int64_t> strides;
};

bool IsRecordKey(const std::string& key) {
  if (key.empty() || key.size() > 64) return false;
  for (char c : key) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_') return false;
  }
  return true;
}

class Unpickler {
 public:
  Unpickler(std::string_view data, const std::string& label)
      : data_(data), label_(label) {}

  // Runs the pickle up to STOP and returns the object it built.
  const Value* Run() {
    while (true) {
      op_position_ = position_;
      const uint8_t op = ReadByte();
      if (op == '.') {
        const Value* result = Pop();
        if (!stack_.empty() || !marks_.empty()) {
          Fail("STOP with values left on the stack");
        }
        return result;
      }
      Step(op);
    }
  }

  // Throws an InputError located at the current opcode.
  [[noreturn]] void Fail(const std::string& message) const {
    VGGT_SLAM_THROW_INPUT(label_ << ": data.pkl byte " << op_position_ << ": "
                                 << message);
  }

 private:
  void Step(uint8_t op) {
    switch (op) {
      case 0x80: {  // PROTO
        const uint8_t protocol = ReadByte();
        if (protocol > 5)
          Fail("unsupported pickle protocol " + std::to_string(protocol));
        break;
      }
      case 0x95:  // FRAME: a length prefix for buffering, no content
        ReadLittle(8);
        break;
      case '(':  // MARK
        if (marks_.size() >= kMaxMarks) Fail("too many nested MARKs");
        marks_.push_back(stack_.size());
        break;
      case '0':  // POP
        if (stack_.size() > Fence()) {
          stack_.pop_back();
        } else if (!marks_.empty()) {
          marks_.pop_back();
        } else {
          Fail("POP on an empty stack");
        }
        break;
      case '1':  // POP_MARK
        PopToMark();
        break;
      case '2':  // DUP
        Push(Top());
        break;
      case 'N':
        Push(New(Kind::kNone));
        break;
      case 0x88:    // NEWTRUE
      case 0x89: {  // NEWFALSE
        Value* value = New(Kind::kBool);
        value->integer = op == 0x88;
        Push(value);
        break;
      }
      case 'J':  // BININT: signed 32-bit
        PushInt(static_cast<int32_t>(static_cast<uint32_t>(ReadLittle(4))));
        break;
      case 'K':  // BININT1
        PushInt(ReadByte());
        break;
      case 'M':  // BININT2
        PushInt(static_cast<int64_t>(ReadLittle(2)));
        break;
      case 0x8a:  // LONG1
        PushLong(ReadByte());
        break;
      case 0x8b:  // LONG4
        PushLong(ReadLength(4));
        break;
      case 'G': {  // BINFLOAT: big-endian IEEE double
        uint64_t bits = 0;
        for (char c : ReadBytes(8)) {
          bits = (bits << 8) | static_cast<uint8_t>(c);
        }
        Value* value = New(Kind::kFloat);
        std::memcpy(&value->real, &bits, sizeof(bits));
        Push(value);
        break;
      }
      case 'X':  // BINUNICODE
        PushText(Kind::kString, ReadLength(4));
        break;
      case 0x8d:  // BINUNICODE8
        PushText(Kind::kString, ReadLength(8));
        break;
      case 0x8c:  // SHORT_BINUNICODE
      case 'U':   // SHORT_BINSTRING
        PushText(Kind::kString, ReadByte());
        break;
      case 'T':  // BINSTRING
        PushText(Kind::kString, ReadLength(4));
        break;
      case 'B':  // BINBYTES
        PushText(Kind::kBytes, ReadLength(4));
        break;
      case 'C':  // SHORT_BINBYTES
        PushText(Kind::kBytes, ReadByte());
        break;
      case 0x8e:  // BINBYTES8
        PushText(Kind::kBytes, ReadLength(8));
        break;
      case ')':
        Push(New(Kind::kTuple));
        break;
      case ']':
      case 0x8f:  // EMPTY_SET: kept as a list, sets never hold tensors
        Push(New(Kind::kList));
        break;
      case '}':
        Push(New(Kind::kDict));
        break;
      case 't':
        PushSequence(Kind::kTuple, PopToMark());
        break;
      case 'l':
      case 0x91:  // FROZENSET
        PushSequence(Kind::kList, PopToMark());
        break;
      case 0x85:
      case 0x86:
      case 0x87: {  // TUPLE1..3
        std::vector<Value*> items(op - 0x84);
        for (size_t i = items.size(); i-- > 0;) items[i] = Pop();
        PushSequence(Kind::kTuple, std::move(items));
        break;
      }
      case 'd': {  // DICT
        Value* dict = New(Kind::kDict);
        SetItems(dict, PopToMark());
        Push(dict);
        break;
      }
      case 'a': {  // APPEND
        Value* item = Pop();
        Extend(Top(), {item});
        break;
      }
      case 'e':     // APPENDS
      case 0x90: {  // ADDITEMS
        std::vector<Value*> items = PopToMark();
        Extend(Top(), items);
        break;
      }
      case 's': {  // SETITEM
        Value* value = Pop();
        Value* key = Pop();
        SetItems(Top(), {key, value});
        break;
      }
      case 'u': {  // SETITEMS
        std::vector<Value*> items = PopToMark();
        SetItems(Top(), items);
        break;
      }
      case 'q':  // BINPUT
        Memoize(ReadByte());
        break;
      case 'r':  // LONG_BINPUT
        Memoize(ReadLittle(4));
        break;
      case 0x94:  // MEMOIZE
        Memoize(memo_.size());
        break;
      case 'h':  // BINGET
        PushMemo(ReadByte());
        break;
      case 'j':  // LONG_BINGET
        PushMemo(ReadLittle(4));
        break;
      case 'c': {  // GLOBAL: "module\nname\n"
        const std::string module = ReadLine();
        const std::string name = ReadLine();
        PushGlobal(module, name);
        break;
      }
      case 0x93: {  // STACK_GLOBAL
        const Value* name = Pop();
        const Value* module = Pop();
        if (module->kind != Kind::kString || name->kind != Kind::kString) {
          Fail("STACK_GLOBAL needs two strings");
        }
        PushGlobal(module->text, name->text);
        break;
      }
      case 'R': {  // REDUCE: callable(*args), modelled, never executed
        const Value* args = Pop();
        const Value* callable = Pop();
        if (args->kind != Kind::kTuple)
          Fail("REDUCE arguments are not a tuple");
        Push(Call(callable, args, 0));
        break;
      }
      case 0x81: {  // NEWOBJ: cls.__new__(cls, *args)
        Pop();
        Push(Placeholder(Pop()));
        break;
      }
      case 0x92: {  // NEWOBJ_EX
        Pop();
        Pop();
        Push(Placeholder(Pop()));
        break;
      }
      case 'b':  // BUILD: the state (e.g. a state_dict's _metadata) is unused
        Pop();
        Top();
        break;
      case 'Q':  // BINPERSID
        Push(PersistentLoad(Pop()));
        break;
      default: {
        char hex[8];
        std::snprintf(hex, sizeof(hex), "0x%02x", op);
        Fail(std::string("unknown or unsupported pickle opcode ") + hex);
      }
    }
  }

  // --- input ---------------------------------------------------------------
  uint8_t ReadByte() {
    if (position_ >= data_.size()) Fail("pickle ends before STOP");
    return static_cast<uint8_t>(data_[position_++]);
  }
  std::string_view ReadBytes(uint64_t count) {
    if (count > data_.size() - position_) {
      Fail("pickle ends inside an argument of " + std::to_string(count) +
           " bytes");
    }
    const std::string_view bytes = data_.substr(position_, count);
    position_ += count;
    return bytes;
  }
  uint64_t ReadLittle(int count) {
    uint64_t value = 0;
    const std::string_view bytes = ReadBytes(count);
    for (int i = count - 1; i >= 0; --i) {
      value = (value << 8) | static_cast<uint8_t>(bytes[i]);
    }
    return value;
  }
  // A length field: 4-byte ones are signed in the pickle format.
  uint64_t ReadLength(int count) {
    const uint64_t length = ReadLittle(count);
    if (count == 4 && (length >> 31) != 0) Fail("negative length");
    return length;
  }
  std::string ReadLine() {
    const size_t end = data_.find('\n', position_);
    if (end == std::string_view::npos || end - position_ > 256) {
      Fail("GLOBAL without a newline-terminated name");
    }
    std::string line(data_.substr(position_, end - position_));
    position_ = end + 1;
    return line;
  }

  // --- stack ---------------------------------------------------------------
  size_t Fence() const { return marks_.empty() ? 0 : marks_.back(); }
  Value* New(Kind kind) {
    if (arena_.size() >= kMaxValues) Fail("pickle builds too many objects");
    arena_.emplace_back();
    arena_.back().kind = kind;
    return &arena_.back();
  }
  void Push(Value* value) {
    if (stack_.size() >= kMaxStack) Fail("pickle stack too deep");
    stack_.push_back(value);
  }
  Value* Top() {
    if (stack_.size() <= Fence()) Fail("stack underflow");
    return stack_.back();
  }
  Value* Pop() {
    Value* value = Top();
    stack_.pop_back();
    return value;
  }
  std::vector<Value*> PopToMark() {
    if (marks_.empty()) Fail("no MARK to pop to");
    const size_t mark = marks_.back();
    marks_.pop_back();
    std::vector<Value*> items(stack_.begin() + mark, stack_.end());
    stack_.resize(mark);
    return items;
  }
  void PushInt(int64_t integer) {
    Value* value = New(Kind::kInt);
    value->integer = integer;
    Push(value);
  }
  // LONG1/LONG4: little-endian two's complement of `count` bytes.
  void PushLong(uint64_t count) {
    if (count > 8) Fail("integer wider than 64 bits");
    const std::string_view bytes = ReadBytes(count);
    uint64_t bits = 0;
    for (size_t i = count; i-- > 0;) {
      bits = (bits << 8) | static_cast<uint8_t>(bytes[i]);
    }
    if (count > 0 && count < 8 && (static_cast<uint8_t>(bytes.back()) & 0x80)) {
      bits |= ~uint64_t{0} << (8 * count);  // sign-extend
    }
    PushInt(static_cast<int64_t>(bits));
  }
  void PushText(Kind kind, uint64_t length) {
    const std::string_view bytes = ReadBytes(length);
    Value* value = New(kind);
    value->text.assign(bytes.data(), bytes.size());
    Push(value);
  }
  void PushSequence(Kind kind, std::vector<Value*> items) {
    Value* value = New(kind);
    value->items = std::move(items);
    Push(value);
  }
  void PushGlobal(const std::string& module, const std::string& name) {
    Value* value = New(Kind::kGlobal);
    value->text = module + "." + name;
    Push(value);
  }
  void Extend(Value* target, const std::vector<Value*>& items) {
    if (target->kind == Kind::kList) {
      target->items.insert(target->items.end(), items.begin(), items.end());
    } else if (target->kind != Kind::kObject) {
      Fail(std::string("APPEND to a ") + KindName(target->kind));
    }
  }
  void SetItems(Value* target, const std::vector<Value*>& items) {
    if (items.size() % 2 != 0) Fail("odd number of items for a dict");
    if (target->kind == Kind::kDict) {
      for (size_t i = 0; i < items.size(); i += 2) {
        target->entries.emplace_back(items[i], items[i + 1]);
      }
    } else if (target->kind != Kind::kObject) {
      Fail(std::string("SETITEM on a ") + KindName(target->kind));
    }
  }
  void Memoize(uint64_t index) {
    if (memo_.size() >= kMaxMemo && memo_.count(index) == 0) {
      Fail("memo too large");
    }
    memo_[index] = Top();
  }
  void PushMemo(uint64_t index) {
    const auto it = memo_.find(index);
    if (it == memo_.end())
      Fail("memo entry " + std::to_string(index) + " missing");
    Push(it->second);
  }

  // --- objects -------------------------------------------------------------
  Value* Placeholder(const Value* made_by) {
    Value* value = New(Kind::kObject);
    value->text = made_by->kind == Kind::kGlobal
                      ? made_by->text
                      : std::string("a ") + KindName(made_by->kind);
    return value;
  }

  int64_t IntArg(const Value* value, const char* what) {
    if (value->kind != Kind::kInt) {
      Fail(std::string(what) + " is a " + KindName(value->kind) +
           ", not an int");
    }
    return value->integer;
  }

  std::vector<int64_t> IntTuple(const Value* value, const char* what) {
    if (value->kind != Kind::kTuple)
      Fail(std::string(what) + " is not a tuple");
    if (value->items.size() > kMaxRank)
      Fail(std::string(what) + " has too many dimensions");
    std::vector<int64_t> ints;
    for (const Value* item : value->items) {
      const int64_t integer = IntArg(item, what);
      if (integer < 0) Fail(std::string(what) + " has a negative entry");
      ints.push_back(integer);
    }
    return ints;
  }

  Value* Call(const Value* callable, const Value* args, int depth) {
    if (callable->kind != Kind::kGlobal) return Placeholder(callable);
    const std::string& name = callable->text;
    const std::vector<Value*>& items = args->items;
    if (name == "torch._utils._rebuild_tensor_v2") {
      // (storage, storage_offset, size, stride, requires_grad,
      //  backward_hooks[, metadata])
      if (items.size() < 4 || items.size() > 7)
        Fail("_rebuild_tensor_v2 needs 6 arguments");
      if (items[0]->kind != Kind::kStorage)
        Fail("_rebuild_tensor_v2 without a storage");
      Value* tensor = New(Kind::kTensor);
      tensor->storage = items[0];
      tensor->offset = IntArg(items[1], "tensor storage offset");
      if (tensor->offset < 0) Fail("negative tensor storage offset");
      tensor->sizes = IntTuple(items[2], "tensor size");
      tensor->strides = IntTuple(items[3], "tensor stride");
      if (tensor->sizes.size() != tensor->strides.size()) {
        Fail("tensor size and stride differ in length");
      }
      return tensor;
    }
    if (name == "torch._utils._rebuild_parameter" ||
        name == "torch._utils._rebuild_parameter_with_state") {
      // (data, requires_grad, backward_hooks[, state]): the data is the tensor
      if (items.empty() || items[0]->kind != Kind::kTensor) {
        Fail(name + " without a tensor");
      }
      return items[0];
    }
    if (name == "torch._tensor._rebuild_from_type_v2") {
      // (func, new_type, args, state): func(*args), with the subclass and
      // its Python state dropped.
      if (items.size() != 4 || items[2]->kind != Kind::kTuple) {
        Fail("_rebuild_from_type_v2 needs (func, type, args, state)");
      }
      if (depth >= kMaxCallDepth)
        Fail("_rebuild_from_type_v2 nested too deeply");
      return Call(items[0], items[2], depth + 1);
    }
    if (name == "torch.jit._pickle.restore_type_tag") {
      // (object, type name): what libtorch's C++ torch::save and
      // pickle_save wrap typed containers in; the object itself.
      if (items.size() != 2) Fail("restore_type_tag needs (object, type)");
      return items[0];
    }
    if (name == "collections.OrderedDict") {
      Value* dict = New(Kind::kDict);
      if (!items.empty()) {
        // OrderedDict(iterable of (key, value) pairs)
        if (items.size() != 1 ||
            (items[0]->kind != Kind::kList && items[0]->kind != Kind::kTuple)) {
          Fail("OrderedDict takes one list of pairs");
        }
        for (const Value* pair : items[0]->items) {
          if (pair->kind != Kind::kTuple || pair->items.size() != 2) {
            Fail("OrderedDict item is not a (key, value) pair");
          }
          dict->entries.emplace_back(pair->items[0], pair->items[1]);
        }
      }
      return dict;
    }
    return Placeholder(callable);
  }

  // ('storage', torch.<T>Storage, key, location, numel)
  Value* PersistentLoad(const Value* pid) {
    if (pid->kind != Kind::kTuple || pid->items.size() != 5 ||
        pid->items[0]->kind != Kind::kString ||
        pid->items[0]->text != "storage") {
      Fail("persistent id is not ('storage', type, key, location, numel)");
    }
    const Value* type = pid->items[1];
    const Value* key = pid->items[2];
    Value* storage = New(Kind::kStorage);
    bool known_type = false;
    for (const auto& [type_name, dtype] : kStorageTypes) {
      if (type->kind == Kind::kGlobal &&
          type->text == "torch." + std::string(type_name)) {
        storage->dtype = dtype;
        known_type = true;
      }
    }
    if (!known_type) {
      Fail("unsupported storage type " +
           (type->kind == Kind::kGlobal ? type->text : KindName(type->kind)) +
           " (supported: torch.FloatStorage, HalfStorage, BFloat16Storage, "
           "DoubleStorage, LongStorage, IntStorage, ShortStorage, "
           "CharStorage, ByteStorage, BoolStorage, ComplexFloatStorage)");
    }
    if (key->kind != Kind::kString || !IsRecordKey(key->text)) {
      Fail("storage key is not a short alphanumeric string");
    }
    storage->key = key->text;
    storage->numel = IntArg(pid->items[4], "storage size");
    if (storage->numel < 0) Fail("negative storage size");
    return storage;
  }

  std::string_view data_;
  const std::string& label_;
  size_t position_ = 0;
  size_t op_position_ = 0;
  std::deque<Value> arena_;  // owns every value; addresses are stable
  std::vector<Value*> stack_;
  std::vector<size_t> marks_;  // stack heights at each MARK
  std::unordered_map<uint64_t, Value*> memo_;
};

std::string Describe(const Value* value) {
  if (value->kind == Kind::kObject) return "object made by " + value->text;
  if (value->kind == Kind::kGlobal) return "global " + value->text;
  return KindName(value->kind);
}

// Collects (name, tensor) pairs from a dict, flattening sub-dicts with '.'.
struct Flattener {
  const std::string& label;
  std::vector<std::pair<std::string, const Value*>> tensors;
  std::vector<std::string> skipped;
  size_t visits = 0;

  void Visit(const Value* dict, const std::string& prefix, int depth) {
    if (depth > kMaxDictDepth) {
      VGGT_SLAM_THROW_INPUT(label << ": dicts nested deeper than "
                                  << kMaxDictDepth << " levels under '"
                                  << prefix << "'");
    }
    for (const auto& [key, value] : dict->entries) {
      if (++visits > kMaxVisits) {
        VGGT_SLAM_THROW_INPUT(label << ": state dict has more than "
                                    << kMaxVisits << " entries");
      }
      std::string name;
      if (key->kind == Kind::kString) {
        name = prefix + key->text;
      } else if (key->kind == Kind::kInt) {
        name = prefix + std::to_string(key->integer);
      } else {
        skipped.push_back(prefix + "<" + KindName(key->kind) + " key> (" +
                          Describe(value) + ")");
        continue;
      }
      if (value->kind == Kind::kTensor) {
        tensors.emplace_back(name, value);
      } else if (value->kind == Kind::kDict) {
        Visit(value, name + ".", depth + 1);
      } else {
        skipped.push_back(name + " (" + Describe(value) + ")");
      }
    }
  }
};

bool Multiply(int64_t a, int64_t b, int64_t* product) {
  return !__builtin_mul_overflow(a, b, product);
}

}  // namespace

std::shared_ptr<const TorchCheckpoint> TorchCheckpoint::FromPickle(
    const std::string& pickle,
    const RecordReader& records,
    const std::string& label) {
  std::shared_ptr<TorchCheckpoint> checkpoint(new TorchCheckpoint());
  checkpoint->path_ = label;
  checkpoint->Load(pickle, records);
  return checkpoint;
}

void TorchCheckpoint::Load(const std::string& pickle,
                           const RecordReader& records) {
  const std::string label = path_.string();
  if (pickle.size() > kMaxPickleBytes) {
    VGGT_SLAM_THROW_INPUT(label << ": data.pkl is larger than "
                                << kMaxPickleBytes << " bytes");
  }
  Unpickler unpickler(pickle, label);
  const Value* root = unpickler.Run();
  if (root->kind != Kind::kDict) {
    VGGT_SLAM_THROW_INPUT(label << ": the saved object is a " << Describe(root)
                                << ", not a dict of tensors");
  }
  const Value* state = root;
  for (const auto& [key, value] : root->entries) {
    if (key->kind == Kind::kString && key->text == "state_dict" &&
        value->kind == Kind::kDict) {
      state = value;
      used_state_dict_entry_ = true;
    }
  }
  Flattener flattener{label, {}, {}, 0};
  flattener.Visit(state, "", 0);
  skipped_ = std::move(flattener.skipped);

  // Storages are read once, when the first tensor needs them.
  std::map<std::string, std::pair<const Value*, const std::string*>> storages;
  for (const auto& [name, tensor] : flattener.tensors) {
    const std::string where = label + ": tensor '" + name + "'";
    const Value* storage = tensor->storage;
    const int64_t item_bytes = static_cast<int64_t>(DTypeSize(storage->dtype));
    auto it = storages.find(storage->key);
    if (it == storages.end()) {
      int64_t storage_bytes = 0;
      if (!Multiply(storage->numel, item_bytes, &storage_bytes)) {
        VGGT_SLAM_THROW_INPUT(where << ": storage size overflows");
      }
      buffers_.push_back(records(storage->key, storage_bytes));
      VGGT_SLAM_CHECK(
          buffers_.back().size() == static_cast<size_t>(storage_bytes),
          "record reader returned the wrong size");
      it = storages
               .emplace(storage->key, std::make_pair(storage, &buffers_.back()))
               .first;
    } else if (it->second.first->dtype != storage->dtype ||
               it->second.first->numel != storage->numel) {
      VGGT_SLAM_THROW_INPUT(where << ": storage '" << storage->key
                                  << "' is declared twice with different "
                                     "types or sizes");
    }
    const std::string& bytes = *it->second.second;

    // Element count and the largest storage index the tensor touches.
    int64_t numel = 1;
    int64_t last = tensor->offset;
    for (size_t d = 0; d < tensor->sizes.size(); ++d) {
      int64_t span = 0;
      if (!Multiply(numel, tensor->sizes[d], &numel) ||
          (tensor->sizes[d] > 0 &&
           (!Multiply(tensor->sizes[d] - 1, tensor->strides[d], &span) ||
            __builtin_add_overflow(last, span, &last)))) {
        VGGT_SLAM_THROW_INPUT(where << ": size/stride arithmetic overflows");
      }
    }
    if (numel > 0 ? last >= storage->numel : tensor->offset > storage->numel) {
      VGGT_SLAM_THROW_INPUT(where << ": storage offset " << tensor->offset
                                  << " with its sizes and strides reaches "
                                     "element "
                                  << last << " of storage '" << storage->key
                                  << "', which has " << storage->numel);
    }
    // Only overlapping strides (e.g. an expanded stride-0 dimension) can give
    // more elements than the storage holds; copying those could be a memory
    // bomb, and no state dict needs them.
    if (numel > storage->numel) {
      VGGT_SLAM_THROW_INPUT(where << ": " << numel << " elements from a "
                                  << storage->numel
                                  << "-element storage (overlapping strides "
                                     "are not supported)");
    }
    bool contiguous = true;
    int64_t expected_stride = 1;
    for (size_t d = tensor->sizes.size(); d-- > 0;) {
      if (tensor->sizes[d] != 1 && tensor->strides[d] != expected_stride) {
        contiguous = false;
      }
      expected_stride *= tensor->sizes[d];
    }

    TensorView view;
    view.dtype = storage->dtype;
    view.shape = tensor->sizes;
    view.num_bytes = static_cast<size_t>(numel * item_bytes);
    const char* base = bytes.data() + tensor->offset * item_bytes;
    if (contiguous || numel == 0) {
      view.data = reinterpret_cast<const std::byte*>(base);
    } else {
      // Gather in C order: walk a multi-index over the shape.
      std::string copy(view.num_bytes, '\0');
      std::vector<int64_t> index(tensor->sizes.size(), 0);
      for (int64_t i = 0; i < numel; ++i) {
        int64_t element = 0;
        for (size_t d = 0; d < index.size(); ++d) {
          element += index[d] * tensor->strides[d];
        }
        std::memcpy(copy.data() + i * item_bytes,
                    base + element * item_bytes,
                    item_bytes);
        for (size_t d = index.size(); d-- > 0;) {
          if (++index[d] < tensor->sizes[d]) break;
          index[d] = 0;
        }
      }
      buffers_.push_back(std::move(copy));
      view.data = reinterpret_cast<const std::byte*>(buffers_.back().data());
    }
    if (!tensors_.emplace(name, std::move(view)).second) {
      VGGT_SLAM_THROW_INPUT(label << ": tensor name '" << name
                                  << "' occurs twice");
    }
    names_.push_back(name);
  }
}

bool TorchCheckpoint::Contains(const std::string& name) const {
  return tensors_.count(name) > 0;
}

const TensorView& TorchCheckpoint::Get(const std::string& name) const {
  const auto it = tensors_.find(name);
  if (it == tensors_.end()) {
    VGGT_SLAM_THROW_INPUT(path_.string() << " has no tensor '" << name << "'");
  }
  return it->second;
}

}  // namespace vggt_slam
