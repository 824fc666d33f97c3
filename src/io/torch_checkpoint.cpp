#include "io/torch_checkpoint.hpp"

#include <fmt/format.h>
#include <unistd.h>
#include <zip.h>

#include <algorithm>
#include <bit>
#include <cstring>
#include <deque>
#include <map>
#include <unordered_map>

#include "fmloc/core.hpp"
#include "io/regular_file.hpp"
#include "io/safetensors.hpp"
#include "io/text.hpp"

namespace fmloc {
namespace {

// What the unpickler builds. Objects live in one arena and name each other by index, so that a
// hostile pickle's cycles or deep nesting cost neither recursion nor leaks.
using Id = std::uint32_t;

enum class Kind : std::uint8_t { none, boolean, integer, real, text, bytes, tuple, list, dict, global, storage, tensor, dtype, scalar };

constexpr std::string_view kKindNames[] = {"None", "bool", "int", "float", "str", "bytes", "tuple", "list", "dict",
                                           "global", "storage", "tensor", "numpy dtype", "numpy scalar"};

struct Object {
  Kind kind = Kind::none;
  std::int64_t number = 0;  // bool, int; a dict: 1 for an OrderedDict; storage: numel; tensor: storage offset
  double real = 0;          // float; a numpy scalar's value
  std::string text;         // str, bytes; global: "module.name"; storage: its type; dtype: "f8"
  std::string key;          // storage: its archive key; dtype: its byte order
  std::vector<Id> items;    // tuple, list; dict: key, value, key, value ...; tensor: its storage
  std::vector<std::int64_t> shape, stride;  // tensor
};

// The globals a checkpoint may name: torch.save's own, and numpy scalars with their dtypes
// (train.py's recalls); protocol 2 writes bytes as _codecs.encode(str, 'latin1').
constexpr std::string_view kOrderedDict = "collections.OrderedDict", kRebuildTensor = "torch._utils._rebuild_tensor_v2",
                           kRebuildParameter = "torch._utils._rebuild_parameter", kNumpyDtype = "numpy.dtype",
                           kEncode = "_codecs.encode";
constexpr std::string_view kNumpyScalars[] = {"numpy.core.multiarray.scalar", "numpy._core.multiarray.scalar"};
constexpr std::string_view kStorageTypes[] = {
    "FloatStorage", "DoubleStorage", "HalfStorage", "BFloat16Storage", "LongStorage", "IntStorage",
    "ShortStorage", "CharStorage",  "ByteStorage", "BoolStorage",     "UntypedStorage"};

bool is_storage_type(std::string_view global) {
  return global.starts_with("torch.") && std::ranges::find(kStorageTypes, global.substr(6)) != std::end(kStorageTypes);
}

bool allowed_global(std::string_view name) {
  return name == kOrderedDict || name == kRebuildTensor || name == kRebuildParameter || name == kNumpyDtype ||
         name == kEncode || std::ranges::find(kNumpyScalars, name) != std::end(kNumpyScalars) || is_storage_type(name);
}

// numpy dtypes of plain numbers, and their sizes.
int numpy_item_size(std::string_view dtype) {
  static constexpr std::pair<std::string_view, int> kSizes[] = {
      {"f2", 2}, {"f4", 4}, {"f8", 8}, {"i1", 1}, {"i2", 2}, {"i4", 4}, {"i8", 8},
      {"u1", 1}, {"u2", 2}, {"u4", 4}, {"u8", 8}, {"b1", 1}};
  for (const auto& [name, size] : kSizes)
    if (name == dtype) return size;
  return 0;
}

std::string_view opcode_name(std::uint8_t op) {
  static constexpr std::pair<char, std::string_view> kNames[] = {
      {'(', "MARK"}, {'.', "STOP"}, {'0', "POP"}, {'1', "POP_MARK"}, {'2', "DUP"}, {'F', "FLOAT"}, {'I', "INT"},
      {'J', "BININT"}, {'K', "BININT1"}, {'L', "LONG"}, {'M', "BININT2"}, {'N', "NONE"}, {'P', "PERSID"},
      {'Q', "BINPERSID"}, {'R', "REDUCE"}, {'S', "STRING"}, {'T', "BINSTRING"}, {'U', "SHORT_BINSTRING"},
      {'V', "UNICODE"}, {'X', "BINUNICODE"}, {'a', "APPEND"}, {'b', "BUILD"}, {'c', "GLOBAL"}, {'d', "DICT"},
      {'}', "EMPTY_DICT"}, {'e', "APPENDS"}, {'g', "GET"}, {'h', "BINGET"}, {'i', "INST"}, {'j', "LONG_BINGET"},
      {'l', "LIST"}, {']', "EMPTY_LIST"}, {'o', "OBJ"}, {'p', "PUT"}, {'q', "BINPUT"}, {'r', "LONG_BINPUT"},
      {'s', "SETITEM"}, {'t', "TUPLE"}, {')', "EMPTY_TUPLE"}, {'u', "SETITEMS"}, {'G', "BINFLOAT"},
      {'\x80', "PROTO"}, {'\x81', "NEWOBJ"}, {'\x82', "EXT1"}, {'\x83', "EXT2"}, {'\x84', "EXT4"},
      {'\x85', "TUPLE1"}, {'\x86', "TUPLE2"}, {'\x87', "TUPLE3"}, {'\x88', "NEWTRUE"}, {'\x89', "NEWFALSE"},
      {'\x8a', "LONG1"}, {'\x8b', "LONG4"}, {'B', "BINBYTES"}, {'C', "SHORT_BINBYTES"},
      {'\x8c', "SHORT_BINUNICODE"}, {'\x8d', "BINUNICODE8"}, {'\x8e', "BINBYTES8"}, {'\x8f', "EMPTY_SET"},
      {'\x90', "ADDITEMS"}, {'\x91', "FROZENSET"}, {'\x92', "NEWOBJ_EX"}, {'\x93', "STACK_GLOBAL"},
      {'\x94', "MEMOIZE"}, {'\x95', "FRAME"}, {'\x96', "BYTEARRAY8"}, {'\x97', "NEXT_BUFFER"},
      {'\x98', "READONLY_BUFFER"}};
  for (const auto& [code, name] : kNames)
    if (static_cast<std::uint8_t>(code) == op) return name;
  return "unknown";
}

// A pickle of plain data, torch tensors and numpy scalars (protocols 2 to 5 as torch.save and
// pickle write them). Nothing is imported or called: each allowed global has its own code here.
class Unpickler {
 public:
  Unpickler(std::string_view bytes, std::string where, std::uint64_t max_objects)
      : bytes_(bytes), where_(std::move(where)), max_objects_(max_objects) {}

  Id run() {
    for (;;) {
      op_at_ = pos_;
      const std::uint8_t op = u8();
      if (op == '.') {
        if (stack_.empty()) fail("STOP with an empty stack");
        return stack_.back();
      }
      step(op);
    }
  }

  const Object& at(Id id) const { return objects_[id]; }

  [[noreturn]] void fail(const std::string& problem) const {
    throw Error(fmt::format("{}: data.pkl byte {}: {}", where_, op_at_, problem));
  }

 private:
  void step(std::uint8_t op) {
    switch (op) {
      case 0x80: {  // PROTO
        const int protocol = u8();
        if (protocol < 2 || protocol > 5) fail(fmt::format("pickle protocol {}, not 2 to 5", protocol));
        return;
      }
      case 0x95: take(8); return;  // FRAME: a length only, the opcodes follow as usual
      case '(': marks_.push_back(stack_.size()); return;
      case '0': pop(); return;
      case '1': pop_mark(); return;
      case '2': push(top()); return;
      case 'N': push(make(Kind::none)); return;
      case 0x88: case 0x89: push(make_number(Kind::boolean, op == 0x88)); return;
      case 'K': push(make_number(Kind::integer, u8())); return;
      case 'M': push(make_number(Kind::integer, little(2))); return;
      case 'J': push(make_number(Kind::integer, static_cast<std::int32_t>(little(4)))); return;
      case 0x8a: push(make_number(Kind::integer, long_int(u8()))); return;
      case 0x8b: push(make_number(Kind::integer, long_int(little(4)))); return;
      case 'G': {
        std::uint64_t bits = 0;
        for (const char c : take(8)) bits = bits << 8 | static_cast<std::uint8_t>(c);  // big-endian
        Id id = make(Kind::real);
        std::memcpy(&objects_[id].real, &bits, 8);
        push(id);
        return;
      }
      case 'X': push(make_text(Kind::text, take(little(4)))); return;
      case 0x8c: push(make_text(Kind::text, take(u8()))); return;
      case 0x8d: push(make_text(Kind::text, take(little(8)))); return;
      case 'B': push(make_text(Kind::bytes, take(little(4)))); return;
      case 'C': push(make_text(Kind::bytes, take(u8()))); return;
      case 0x8e: case 0x96: push(make_text(Kind::bytes, take(little(8)))); return;
      case ')': push(make(Kind::tuple)); return;
      case 't': case 0x91: push(make_container(Kind::tuple, pop_mark())); return;  // FROZENSET: as a tuple
      case 0x85: case 0x86: case 0x87: {
        std::vector<Id> items(op - 0x84);
        for (auto it = items.rbegin(); it != items.rend(); ++it) *it = pop();
        push(make_container(Kind::tuple, std::move(items)));
        return;
      }
      case ']': case 0x8f: push(make(Kind::list)); return;  // EMPTY_SET: as a list
      case 'l': push(make_container(Kind::list, pop_mark())); return;
      case 'a': {
        const Id item = pop();
        add_items(Kind::list, top(), {item});
        return;
      }
      case 'e': case 0x90: {
        std::vector<Id> items = pop_mark();
        add_items(Kind::list, top(), items);
        return;
      }
      case '}': push(make(Kind::dict)); return;
      case 'd': {
        const Id dict = make_container(Kind::dict, pop_mark());
        if (objects_[dict].items.size() % 2) fail("DICT of an odd number of items");
        push(dict);
        return;
      }
      case 's': {
        const Id value = pop(), key = pop();
        add_items(Kind::dict, top(), {key, value});
        return;
      }
      case 'u': {
        std::vector<Id> items = pop_mark();
        if (items.size() % 2) fail("SETITEMS of an odd number of items");
        add_items(Kind::dict, top(), items);
        return;
      }
      case 'h': push(memo_get(u8())); return;
      case 'j': push(memo_get(little(4))); return;
      case 'q': memo_put(u8()); return;
      case 'r': memo_put(little(4)); return;
      case 0x94: memo_put(memo_.size()); return;
      case 'c': {
        const std::string module(line()), name(line());
        push(global(module + "." + name));
        return;
      }
      case 0x93: {
        const Id name = pop(), module = pop();
        if (kind(name) != Kind::text || kind(module) != Kind::text) fail("STACK_GLOBAL of a non-string");
        push(global(objects_[module].text + "." + objects_[name].text));
        return;
      }
      case 'Q': push(persistent(pop())); return;
      case 'R': {
        const Id args = pop(), callable = pop();
        push(reduce(callable, args));
        return;
      }
      case 'b': {
        const Id state = pop();
        build(top(), state);
        return;
      }
      default:
        fail(fmt::format("opcode {} (0x{:02x}) is not allowed in a checkpoint; fmloc reads plain data, tensors and "
                         "numpy scalars only", opcode_name(op), op));
    }
  }

  // Input.
  std::string_view take(std::uint64_t n) {
    if (n > bytes_.size() - pos_) fail(fmt::format("truncated: {} bytes needed, {} left", n, bytes_.size() - pos_));
    const std::string_view piece = bytes_.substr(pos_, n);
    pos_ += n;
    return piece;
  }
  std::uint8_t u8() { return static_cast<std::uint8_t>(take(1)[0]); }
  std::uint64_t little(int n) {
    std::uint64_t v = 0;
    const std::string_view b = take(n);
    for (int i = n - 1; i >= 0; --i) v = v << 8 | static_cast<std::uint8_t>(b[i]);
    return v;
  }
  std::int64_t long_int(std::uint64_t n) {  // LONG1, LONG4: little-endian two's complement
    if (n > 8) fail(fmt::format("an integer of {} bytes; fmloc reads up to 8", n));
    if (n == 0) return 0;
    const std::uint64_t v = little(static_cast<int>(n));
    const int shift = 64 - 8 * static_cast<int>(n);
    return static_cast<std::int64_t>(v << shift) >> shift;
  }
  std::string_view line() {
    const std::size_t end = bytes_.find('\n', pos_);
    if (end == std::string_view::npos) fail("truncated: GLOBAL without its newline");
    const std::size_t length = end - pos_;
    return take(length + 1).substr(0, length);
  }

  // Objects.
  void count(std::size_t n) {
    made_ += n;
    if (made_ > max_objects_) fail(fmt::format("more than {} objects", max_objects_));
  }
  Id make(Kind kind) {
    count(1);
    objects_.push_back({.kind = kind});
    return static_cast<Id>(objects_.size() - 1);
  }
  Id make_number(Kind kind, std::int64_t value) {
    const Id id = make(kind);
    objects_[id].number = value;
    return id;
  }
  Id make_text(Kind kind, std::string_view text) {
    const Id id = make(kind);
    objects_[id].text = text;
    return id;
  }
  Id make_container(Kind kind, std::vector<Id> items) {
    count(items.size());
    const Id id = make(kind);
    objects_[id].items = std::move(items);
    return id;
  }
  void add_items(Kind container, Id to, const std::vector<Id>& items) {
    if (kind(to) != container)
      fail(fmt::format("{} into a {}", container == Kind::dict ? "SETITEM" : "APPEND", kind_name(to)));
    count(items.size());
    objects_[to].items.insert(objects_[to].items.end(), items.begin(), items.end());
  }
  Kind kind(Id id) const { return objects_[id].kind; }
  std::string_view kind_name(Id id) const { return kKindNames[static_cast<int>(kind(id))]; }

  // The stack.
  void push(Id id) {
    count(1);
    stack_.push_back(id);
  }
  Id top() {
    if (stack_.size() <= (marks_.empty() ? 0 : marks_.back())) fail("stack underflow");
    return stack_.back();
  }
  Id pop() {
    const Id id = top();
    stack_.pop_back();
    return id;
  }
  std::vector<Id> pop_mark() {
    if (marks_.empty()) fail("no MARK to pop to");
    std::vector<Id> items(stack_.begin() + static_cast<std::ptrdiff_t>(marks_.back()), stack_.end());
    stack_.resize(marks_.back());
    marks_.pop_back();
    return items;
  }
  Id memo_get(std::uint64_t index) {
    const auto it = memo_.find(index);
    if (it == memo_.end()) fail(fmt::format("memo {} was never stored", index));
    return it->second;
  }
  void memo_put(std::uint64_t index) {
    count(1);
    memo_[index] = top();
  }

  Id global(const std::string& name) {
    if (!allowed_global(name))
      fail(fmt::format("global {} is not allowed in a checkpoint (fmloc never imports or runs anything from it; "
                       "it accepts OrderedDicts, torch tensors and storages, numpy scalars)",
                       printable(name)));
    return make_text(Kind::global, name);
  }

  const Object& tuple_of(Id args, std::size_t min, std::size_t max, std::string_view what) {
    const Object& t = objects_[args];
    if (t.kind != Kind::tuple || t.items.size() < min || t.items.size() > max)
      fail(fmt::format("{} takes a tuple of {} arguments, not a {} of {}", what, min, kind_name(args), t.items.size()));
    return t;
  }
  const Object& expect(Id id, Kind k, std::string_view what) {
    if (kind(id) != k) fail(fmt::format("{} is a {}, not a {}", what, kind_name(id), kKindNames[static_cast<int>(k)]));
    return objects_[id];
  }
  std::vector<std::int64_t> ints_of(Id id, std::string_view what) {
    std::vector<std::int64_t> values;
    for (const Id item : expect(id, Kind::tuple, what).items) {
      const std::int64_t v = expect(item, Kind::integer, what).number;
      if (v < 0) fail(fmt::format("{} holds {}", what, v));
      values.push_back(v);
    }
    return values;
  }

  // ('storage', torch.XStorage, key, location, numel), as torch.save's persistent_id writes it.
  Id persistent(Id pid) {
    const Object& t = tuple_of(pid, 5, 5, "a persistent id");
    const Id type = t.items[1], key = t.items[2], numel = t.items[4];
    if (kind(t.items[0]) != Kind::text || objects_[t.items[0]].text != "storage")
      fail("a persistent id that is not a ('storage', ...) tuple");
    if (kind(type) != Kind::global || !is_storage_type(objects_[type].text))
      fail("a persistent id whose storage type is not a torch storage type");
    expect(key, Kind::text, "a storage key");
    expect(t.items[3], Kind::text, "a storage location");
    if (expect(numel, Kind::integer, "a storage size").number < 0) fail("a storage of negative size");
    const Id id = make_text(Kind::storage, objects_[type].text);
    objects_[id].key = objects_[key].text;
    objects_[id].number = objects_[numel].number;
    return id;
  }

  Id reduce(Id callable, Id args) {
    const std::string name = expect(callable, Kind::global, "a REDUCE's callable").text;
    if (name == kOrderedDict) {
      tuple_of(args, 0, 0, name);
      return make_number(Kind::dict, 1);
    }
    if (name == kRebuildTensor) {  // (storage, offset, size, stride, requires_grad, hooks[, metadata])
      const Object& a = tuple_of(args, 6, 7, name);
      expect(a.items[0], Kind::storage, "a tensor's storage");
      const std::int64_t offset = expect(a.items[1], Kind::integer, "a tensor's storage offset").number;
      if (offset < 0) fail("a tensor's storage offset is negative");
      auto shape = ints_of(a.items[2], "a tensor's size"), stride = ints_of(a.items[3], "a tensor's stride");
      if (shape.size() != stride.size()) fail("a tensor's size and stride differ in length");
      const Id tensor = make_number(Kind::tensor, offset);
      objects_[tensor].items = {a.items[0]};
      objects_[tensor].shape = std::move(shape);
      objects_[tensor].stride = std::move(stride);
      return tensor;
    }
    if (name == kRebuildParameter) {  // (tensor, requires_grad, hooks): the tensor as data
      const Id data = tuple_of(args, 3, 3, name).items[0];
      expect(data, Kind::tensor, "a parameter's data");
      return data;
    }
    if (name == kNumpyDtype) {  // ('f8', align, copy)
      const std::string& dtype = expect(tuple_of(args, 1, 3, name).items[0], Kind::text, "a numpy dtype").text;
      if (numpy_item_size(dtype) == 0) fail(fmt::format("numpy dtype '{}' is not a plain number's", printable(dtype)));
      const Id id = make_text(Kind::dtype, dtype);
      objects_[id].key = "<";
      return id;
    }
    if (std::ranges::find(kNumpyScalars, name) != std::end(kNumpyScalars)) return numpy_scalar(tuple_of(args, 2, 2, name));
    if (name == kEncode) {  // (text, 'latin1'): the bytes whose latin-1 decoding the text is
      const Object& a = tuple_of(args, 2, 2, name);
      if (expect(a.items[1], Kind::text, "an encoding").text != "latin1") fail("_codecs.encode other than latin1");
      return make_text(Kind::bytes, latin1(expect(a.items[0], Kind::text, "encoded text").text));
    }
    fail(fmt::format("calling {} is not allowed in a checkpoint", printable(name)));
  }

  std::string latin1(const std::string& utf8) {
    std::string out;
    for (std::size_t i = 0; i < utf8.size(); ++i) {
      const auto c = static_cast<std::uint8_t>(utf8[i]);
      if (c < 0x80) {
        out += static_cast<char>(c);
      } else if ((c == 0xc2 || c == 0xc3) && i + 1 < utf8.size() && (utf8[i + 1] & 0xc0) == 0x80) {
        out += static_cast<char>((c & 0x03) << 6 | (utf8[++i] & 0x3f));
      } else {
        fail("_codecs.encode of text that is not latin-1");
      }
    }
    return out;
  }

  Id numpy_scalar(const Object& args) {
    const Object& dtype = expect(args.items[0], Kind::dtype, "a numpy scalar's dtype");
    const std::string& raw = expect(args.items[1], Kind::bytes, "a numpy scalar's value").text;
    const int size = numpy_item_size(dtype.text);
    if (static_cast<int>(raw.size()) != size)
      fail(fmt::format("a numpy {} scalar of {} bytes", dtype.text, raw.size()));
    if (dtype.key == ">" && size > 1) fail("a big-endian numpy scalar");
    std::uint64_t bits = 0;
    std::memcpy(&bits, raw.data(), raw.size());  // little-endian, as the hosts fmloc runs on
    double value = 0;
    const int shift = 64 - 8 * size;
    switch (dtype.text[0]) {
      case 'f':
        if (size == 8) std::memcpy(&value, &bits, 8);
        else if (size == 4) value = std::bit_cast<float>(static_cast<std::uint32_t>(bits));
        else value = f16_to_f32(static_cast<std::uint16_t>(bits));
        break;
      case 'i': value = static_cast<double>(static_cast<std::int64_t>(bits << shift) >> shift); break;
      default: value = static_cast<double>(bits);
    }
    const Id id = make(Kind::scalar);
    objects_[id].real = value;
    return id;
  }

  // BUILD: the state of an OrderedDict (state_dict's _metadata, kept as data) or of a numpy dtype.
  void build(Id target, Id state) {
    const Object& t = objects_[target];
    if (t.kind == Kind::dict && t.number == 1) return;
    if (t.kind == Kind::dtype) {  // (version, byte order, ...)
      const Object& s = tuple_of(state, 2, 9, "a numpy dtype's state");
      objects_[target].key = expect(s.items[1], Kind::text, "a numpy dtype's byte order").text;
      return;
    }
    fail(fmt::format("BUILD of a {} is not allowed in a checkpoint", kind_name(target)));
  }

  std::string_view bytes_;
  std::string where_;
  std::uint64_t max_objects_, made_ = 0;
  std::size_t pos_ = 0, op_at_ = 0;
  std::deque<Object> objects_;  // a deque: references to objects stay valid while more are made
  std::vector<Id> stack_;
  std::vector<std::size_t> marks_;
  std::unordered_map<std::uint64_t, Id> memo_;
};

constexpr std::uint8_t kLegacyMagic[] = {0x80, 0x02, 0x8a, 0x0a, 0x6c, 0xfc, 0x9c, 0x46,
                                         0xf9, 0x20, 0x6a, 0xa8, 0x50, 0x19};

// The zip archive, opened from fmloc's own descriptor of the file.
class Archive {
 public:
  Archive(const std::filesystem::path& file, std::string where) : where_(std::move(where)) {
    std::uint64_t size = 0;
    const int fd = open_regular_file(file, size);
    std::uint8_t head[sizeof kLegacyMagic] = {};
    const bool legacy = ::pread(fd, head, sizeof head, 0) == static_cast<ssize_t>(sizeof head) &&
                        std::memcmp(head, kLegacyMagic, sizeof head) == 0;
    int code = 0;
    zip_ = legacy ? nullptr : zip_fdopen(fd, ZIP_CHECKCONS, &code);
    if (zip_ == nullptr) {
      ::close(fd);  // zip_fdopen leaves it open when it fails
      if (legacy)
        throw Error(where_ + ": a PyTorch checkpoint in the legacy format of torch < 1.6, not a zip archive; re-save "
                    "it with Python: torch.save(torch.load(f), f, _use_new_zipfile_serialization=True)");
      zip_error_t error;
      zip_error_init_with_code(&error, code);
      const std::string reason = zip_error_strerror(&error);
      zip_error_fini(&error);
      throw Error(where_ + ": not a PyTorch checkpoint (the zip archive torch.save writes): " + reason);
    }
  }
  ~Archive() { zip_discard(zip_); }
  Archive(const Archive&) = delete;
  Archive& operator=(const Archive&) = delete;

  std::uint64_t entries() const { return static_cast<std::uint64_t>(zip_get_num_entries(zip_, 0)); }
  std::string name(std::uint64_t index) const {
    const char* name = zip_get_name(zip_, index, ZIP_FL_ENC_RAW);
    return name ? name : "";
  }
  // The index of the entry of that name, or -1.
  std::int64_t find(const std::string& name) const { return zip_name_locate(zip_, name.c_str(), ZIP_FL_ENC_RAW); }
  std::uint64_t size(std::int64_t index) const {
    zip_stat_t st;
    zip_stat_init(&st);
    if (zip_stat_index(zip_, static_cast<std::uint64_t>(index), 0, &st) != 0 || !(st.valid & ZIP_STAT_SIZE))
      throw Error(fmt::format("{}: entry {}: cannot read its size: {}", where_, printable(name(index)), zip_strerror(zip_)));
    return st.size;
  }
  // The entry's bytes into out (its size() bytes), checked against its CRC.
  void read(std::int64_t index, void* out, std::uint64_t n) const {
    const std::string what = fmt::format("{}: entry {}", where_, printable(name(index)));
    zip_file_t* f = zip_fopen_index(zip_, static_cast<std::uint64_t>(index), 0);
    if (f == nullptr) throw Error(what + ": cannot open: " + zip_strerror(zip_));
    std::uint64_t done = 0;
    char extra;
    zip_int64_t got = 1;
    while (done < n && (got = zip_fread(f, static_cast<char*>(out) + done, n - done)) > 0) done += static_cast<std::uint64_t>(got);
    // One byte more must give the end: that is where libzip checks the CRC.
    if (got > 0) got = zip_fread(f, &extra, 1);
    const std::string reason = got < 0 ? zip_file_strerror(f) : "";
    zip_fclose(f);
    if (got != 0 || done != n)
      throw Error(what + ": " + (got < 0 ? reason : fmt::format("holds other than the {} bytes it declares", n)));
  }
  std::string read_text(std::int64_t index, std::uint64_t max_bytes) const {
    const std::uint64_t n = size(index);
    if (n > max_bytes)
      throw Error(fmt::format("{}: entry {} has {} bytes, more than the {} fmloc reads", where_, printable(name(index)),
                              n, byte_count_text(max_bytes)));
    std::string text(n, '\0');
    read(index, text.data(), n);
    return text;
  }

 private:
  std::string where_;
  zip_t* zip_ = nullptr;
};

// The archive's one `<top folder>/data.pkl`: torch.save names the folder after the file.
std::string archive_prefix(const Archive& zip, const std::string& where, const TorchCheckpointLimits& limits) {
  const std::uint64_t n = zip.entries();
  if (n > limits.max_entries)
    throw Error(fmt::format("{}: {} zip entries, more than the {} fmloc reads", where, n, limits.max_entries));
  std::string prefix;
  for (std::uint64_t i = 0; i < n; ++i) {
    const std::string name = zip.name(i);
    const std::size_t slash = name.find('/');
    if (slash == std::string::npos || slash == 0 || name.substr(slash) != "/data.pkl") continue;
    if (!prefix.empty())
      throw Error(fmt::format("{}: two data.pkl entries, {}data.pkl and {}", where, printable(prefix), printable(name)));
    prefix = name.substr(0, slash + 1);
  }
  if (prefix.empty()) throw Error(where + ": no FOLDER/data.pkl entry: not a checkpoint as torch.save writes it");
  return prefix;
}

// The value of a dict's text key (the last one, as Python keeps it), or nullptr.
const Id* dict_value(const Unpickler& pickle, const Object& dict, std::string_view key) {
  for (std::size_t i = dict.items.size(); i >= 2; i -= 2)
    if (const Object& k = pickle.at(dict.items[i - 2]); k.kind == Kind::text && k.text == key) return &dict.items[i - 1];
  return nullptr;
}

}  // namespace

TorchCheckpoint::TorchCheckpoint(const std::filesystem::path& file, const TorchCheckpointLimits& limits) : file_(file) {
  const std::string where = file.string();
  const Archive zip(file, where);
  const std::string prefix = archive_prefix(zip, where, limits);
  if (const std::int64_t order = zip.find(prefix + "byteorder"); order >= 0 && zip.read_text(order, 16) != "little")
    throw Error(where + ": a big-endian checkpoint (" + prefix + "byteorder); fmloc reads little-endian ones");

  const std::string pickle_bytes = zip.read_text(zip.find(prefix + "data.pkl"), limits.max_pickle_bytes);
  Unpickler pickle(pickle_bytes, where, limits.max_objects);
  const Object& top = pickle.at(pickle.run());
  if (top.kind != Kind::dict) throw Error(where + ": data.pkl holds a " + std::string(kKindNames[static_cast<int>(top.kind)]) + ", not a dict");
  for (std::size_t i = 0; i + 1 < top.items.size(); i += 2)
    if (const Object& k = pickle.at(top.items[i]), &v = pickle.at(top.items[i + 1]); k.kind == Kind::text && v.kind == Kind::integer)
      integers_.emplace_back(k.text, v.number);
  const Id* state = dict_value(pickle, top, "state_dict");
  const Object& dict = state ? pickle.at(*state) : top;
  if (dict.kind != Kind::dict) throw Error(where + ": its state_dict is not a dict");

  // Entries in the order of their first key, with the last value of a repeated key (as Python's dict).
  std::vector<std::pair<std::string, Id>> entries;
  std::map<std::string, std::size_t, std::less<>> position;
  for (std::size_t i = 0; i + 1 < dict.items.size(); i += 2) {
    const Object& k = pickle.at(dict.items[i]);
    if (k.kind != Kind::text) throw Error(where + ": a state_dict key that is not a string");
    if (pickle.at(dict.items[i + 1]).kind != Kind::tensor)
      throw Error(fmt::format("{}: state_dict entry '{}' is a {}, not a tensor", where, printable(k.text),
                              kKindNames[static_cast<int>(pickle.at(dict.items[i + 1]).kind)]));
    const auto [it, fresh] = position.try_emplace(k.text, entries.size());
    if (fresh) entries.emplace_back(k.text, dict.items[i + 1]);
    else entries[it->second].second = dict.items[i + 1];
  }
  if (entries.size() > limits.max_tensors)
    throw Error(fmt::format("{}: {} tensors, more than the {} fmloc reads", where, entries.size(), limits.max_tensors));

  // Each storage is read once; a tensor that is all of its storage, in order, takes it over.
  std::map<std::string, std::vector<float>> storages;
  std::map<std::string, int> uses;
  for (const auto& entry : entries) ++uses[pickle.at(pickle.at(entry.second).items[0]).key];
  std::uint64_t total_bytes = 0;
  const auto add_bytes = [&](std::uint64_t bytes) {
    total_bytes += bytes;
    if (total_bytes > limits.max_tensor_bytes)
      throw Error(fmt::format("{}: tensors of more than {} in all", where, byte_count_text(limits.max_tensor_bytes)));
  };
  for (const auto& [name, id] : entries) {
    const Object& t = pickle.at(id);
    const Object& s = pickle.at(t.items[0]);
    const std::string what = fmt::format("{}: tensor '{}'", where, printable(name));
    if (s.text != "torch.FloatStorage")
      throw Error(fmt::format("{} is stored as {}; fmloc reads float32 tensors (torch.FloatStorage) only", what, s.text));
    std::uint64_t numel = 1, extent = 1;
    for (std::size_t d = 0; d < t.shape.size(); ++d) {
      if (t.shape[d] != 0 && numel > (std::uint64_t{1} << 60) / static_cast<std::uint64_t>(t.shape[d]))
        throw Error(what + ": shape " + shape_string(t.shape) + " is too large");
      numel *= static_cast<std::uint64_t>(t.shape[d]);
      if (t.shape[d] > 0 && t.stride[d] > 0) {
        const std::uint64_t step = static_cast<std::uint64_t>(t.shape[d] - 1) * static_cast<std::uint64_t>(t.stride[d]);
        extent += step;
        if (step > static_cast<std::uint64_t>(s.number) || extent > static_cast<std::uint64_t>(s.number))
          throw Error(what + ": its strides go past its storage");
      }
    }
    if (numel > 0 && static_cast<std::uint64_t>(t.number) + extent > static_cast<std::uint64_t>(s.number))
      throw Error(fmt::format("{}: {} at offset {} with strides {} needs more than the {} values of its storage", what,
                              shape_string(t.shape), t.number, shape_string(t.stride), s.number));
    if (static_cast<std::uint64_t>(s.number) > limits.max_tensor_bytes / 4)
      throw Error(fmt::format("{}: a storage of {} values, more than the {} of tensors fmloc reads", what, s.number,
                              byte_count_text(limits.max_tensor_bytes)));
    auto found = storages.find(s.key);
    if (found == storages.end()) {
      const std::int64_t index = zip.find(prefix + "data/" + s.key);
      if (index < 0) throw Error(fmt::format("{}: its storage {}data/{} is missing", what, printable(prefix), printable(s.key)));
      const std::uint64_t bytes = zip.size(index);
      if (bytes != static_cast<std::uint64_t>(s.number) * 4)
        throw Error(fmt::format("{}: its storage holds {} bytes, not the {} float32 values it declares", what, bytes, s.number));
      add_bytes(bytes);
      std::vector<float> values(static_cast<std::size_t>(s.number));
      zip.read(index, values.data(), bytes);
      found = storages.emplace(s.key, std::move(values)).first;
    }
    CheckpointTensor tensor{name, t.shape, {}};
    std::vector<float>& storage = found->second;
    if (storage.size() != static_cast<std::uint64_t>(s.number))  // the same key under two sizes
      throw Error(fmt::format("{}: its storage {} is declared with {} values and with {}", what, printable(s.key),
                              s.number, storage.size()));
    bool in_order = t.number == 0 && numel == storage.size();
    for (std::size_t d = t.shape.size(), step = 1; d-- > 0; step *= static_cast<std::size_t>(t.shape[d]))
      in_order = in_order && (t.shape[d] == 1 || static_cast<std::size_t>(t.stride[d]) == step);
    if (in_order && uses[s.key] == 1) {
      tensor.values = std::move(storage);
    } else {  // a view: walk its indices, last dimension fastest
      add_bytes(numel * 4);
      tensor.values.resize(numel);
      std::vector<std::int64_t> index(t.shape.size(), 0);
      for (std::uint64_t i = 0; i < numel; ++i) {
        std::int64_t at = t.number;
        for (std::size_t d = 0; d < index.size(); ++d) at += index[d] * t.stride[d];
        tensor.values[i] = storage[static_cast<std::size_t>(at)];
        for (std::size_t d = index.size(); d-- > 0 && ++index[d] == t.shape[d];) index[d] = 0;
      }
    }
    tensors_.push_back(std::move(tensor));
  }
}

const CheckpointTensor* TorchCheckpoint::find(std::string_view name) const {
  for (const auto& t : tensors_)
    if (t.name == name) return &t;
  return nullptr;
}

const CheckpointTensor& TorchCheckpoint::tensor(std::string_view name) const {
  if (const auto* t = find(name)) return *t;
  throw Error(fmt::format("{}: the checkpoint has no tensor '{}'", file_.string(), printable(name)));
}

std::optional<std::int64_t> TorchCheckpoint::integer(std::string_view key) const {
  for (auto it = integers_.rbegin(); it != integers_.rend(); ++it)
    if (it->first == key) return it->second;
  return std::nullopt;
}

}  // namespace fmloc
