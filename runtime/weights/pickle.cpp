#include "runtime/weights/pickle.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string_view>
#include <unordered_map>
#include <utility>

namespace dytanvo::weights::pickle {

Value* Arena::make(Kind kind) {
  Value& v = values.emplace_back();
  v.kind = kind;
  return &v;
}

std::optional<DType> storage_dtype(const std::string& global_name) {
  static const std::array<std::pair<std::string_view, DType>, 10> kStorages{{
      {"torch.FloatStorage", DType::F32},
      {"torch.HalfStorage", DType::F16},
      {"torch.BFloat16Storage", DType::BF16},
      {"torch.DoubleStorage", DType::F64},
      {"torch.LongStorage", DType::I64},
      {"torch.IntStorage", DType::I32},
      {"torch.ShortStorage", DType::I16},
      {"torch.CharStorage", DType::I8},
      {"torch.ByteStorage", DType::U8},
      {"torch.BoolStorage", DType::BOOL},
  }};
  for (const auto& [name, dtype] : kStorages)
    if (name == global_name) return dtype;
  return std::nullopt;
}

namespace {

// Names of all pickle opcodes, so that a refusal can say which one it met.
std::string opcode_name(uint8_t op) {
  static const std::unordered_map<uint8_t, std::string_view> kNames{
      {'(', "MARK"},          {'.', "STOP"},           {'0', "POP"},           {'1', "POP_MARK"},
      {'2', "DUP"},           {'F', "FLOAT"},          {'I', "INT"},           {'J', "BININT"},
      {'K', "BININT1"},       {'L', "LONG"},           {'M', "BININT2"},       {'N', "NONE"},
      {'P', "PERSID"},        {'Q', "BINPERSID"},      {'R', "REDUCE"},        {'S', "STRING"},
      {'T', "BINSTRING"},     {'U', "SHORT_BINSTRING"}, {'V', "UNICODE"},      {'X', "BINUNICODE"},
      {'a', "APPEND"},        {'b', "BUILD"},          {'c', "GLOBAL"},        {'d', "DICT"},
      {'}', "EMPTY_DICT"},    {'e', "APPENDS"},        {'g', "GET"},           {'h', "BINGET"},
      {'i', "INST"},          {'j', "LONG_BINGET"},    {'l', "LIST"},          {']', "EMPTY_LIST"},
      {'o', "OBJ"},           {'p', "PUT"},            {'q', "BINPUT"},        {'r', "LONG_BINPUT"},
      {'s', "SETITEM"},       {'t', "TUPLE"},          {')', "EMPTY_TUPLE"},   {'u', "SETITEMS"},
      {'G', "BINFLOAT"},      {0x80, "PROTO"},         {0x81, "NEWOBJ"},       {0x82, "EXT1"},
      {0x83, "EXT2"},         {0x84, "EXT4"},          {0x85, "TUPLE1"},       {0x86, "TUPLE2"},
      {0x87, "TUPLE3"},       {0x88, "NEWTRUE"},       {0x89, "NEWFALSE"},     {0x8a, "LONG1"},
      {0x8b, "LONG4"},        {'B', "BINBYTES"},       {'C', "SHORT_BINBYTES"}, {0x8c, "SHORT_BINUNICODE"},
      {0x8d, "BINUNICODE8"},  {0x8e, "BINBYTES8"},     {0x8f, "EMPTY_SET"},    {0x90, "ADDITEMS"},
      {0x91, "FROZENSET"},    {0x92, "NEWOBJ_EX"},     {0x93, "STACK_GLOBAL"}, {0x94, "MEMOIZE"},
      {0x95, "FRAME"},        {0x96, "BYTEARRAY8"},    {0x97, "NEXT_BUFFER"},  {0x98, "READONLY_BUFFER"},
  };
  char hex[8];
  std::snprintf(hex, sizeof hex, "0x%02x", op);
  const auto it = kNames.find(op);
  return it == kNames.end() ? std::string("unknown opcode ") + hex : std::string(it->second) + " (" + hex + ")";
}

bool is_valid_utf8(std::string_view s) {
  size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<uint8_t>(s[i]);
    size_t extra;
    uint32_t cp;
    if (c < 0x80) {
      ++i;
      continue;
    } else if ((c & 0xe0) == 0xc0) {
      extra = 1, cp = c & 0x1f;
    } else if ((c & 0xf0) == 0xe0) {
      extra = 2, cp = c & 0x0f;
    } else if ((c & 0xf8) == 0xf0) {
      extra = 3, cp = c & 0x07;
    } else {
      return false;
    }
    if (s.size() - i <= extra) return false;
    for (size_t k = 1; k <= extra; ++k) {
      const auto cc = static_cast<uint8_t>(s[i + k]);
      if ((cc & 0xc0) != 0x80) return false;
      cp = (cp << 6) | (cc & 0x3f);
    }
    static constexpr uint32_t kMinForLength[4] = {0, 0x80, 0x800, 0x10000};
    if (cp < kMinForLength[extra] || cp > 0x10ffff) return false;  // overlong or out of range
    i += extra + 1;
  }
  return true;
}

// numpy dtype strings as pickled ("f8", "<f4", ...) to our dtypes.
std::optional<DType> numpy_dtype(std::string_view s) {
  static const std::array<std::pair<std::string_view, DType>, 11> kTypes{{{"f8", DType::F64},
                                                                           {"f4", DType::F32},
                                                                           {"f2", DType::F16},
                                                                           {"i8", DType::I64},
                                                                           {"i4", DType::I32},
                                                                           {"i2", DType::I16},
                                                                           {"i1", DType::I8},
                                                                           {"u1", DType::U8},
                                                                           {"b1", DType::BOOL},
                                                                           {"float64", DType::F64},
                                                                           {"float32", DType::F32}}};
  for (const auto& [name, dtype] : kTypes)
    if (name == s) return dtype;
  return std::nullopt;
}

// Globals that may appear. Everything else is refused when the GLOBAL opcode names it.
bool is_allowed_global(const std::string& name) {
  static const std::array<std::string_view, 12> kAllowed{{
      "collections.OrderedDict",
      "torch._utils._rebuild_tensor",
      "torch._utils._rebuild_tensor_v2",
      "torch._utils._rebuild_parameter",
      "_codecs.encode",
      "numpy.core.multiarray._reconstruct",
      "numpy._core.multiarray._reconstruct",
      "numpy.core.multiarray.scalar",
      "numpy._core.multiarray.scalar",
      "numpy.ndarray",
      "numpy.dtype",
      "torch.Size",
  }};
  for (const auto& a : kAllowed)
    if (a == name) return true;
  return storage_dtype(name).has_value();
}

class Machine {
 public:
  Machine(std::span<const std::byte> data, Arena& arena, const PersistentLoader& persistent_load,
          const std::string& source)
      : data_(data), arena_(arena), persistent_load_(persistent_load), source_(source) {}

  Result run() {
    while (true) {
      const size_t op_offset = pos_;
      const uint8_t op = read_u8();
      op_offset_ = op_offset;
      if (op == '.') {
        Value* root = pop();
        return {root, pos_};
      }
      step(op);
    }
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw WeightError(source_ + ": pickle: " + what + " (at byte " + std::to_string(op_offset_) + ")");
  }

  // ---- input -----------------------------------------------------------------------------
  std::span<const std::byte> take(uint64_t n) {
    if (n > data_.size() - pos_) fail("truncated: needs " + std::to_string(n) + " more bytes, " +
                                      std::to_string(data_.size() - pos_) + " left");
    auto s = data_.subspan(pos_, static_cast<size_t>(n));
    pos_ += static_cast<size_t>(n);
    return s;
  }
  uint64_t read_le(size_t n) {
    const auto s = take(n);
    uint64_t v = 0;
    for (size_t i = n; i-- > 0;) v = (v << 8) | static_cast<uint8_t>(s[i]);
    return v;
  }
  uint8_t read_u8() { return static_cast<uint8_t>(read_le(1)); }
  std::string read_text(uint64_t n) {
    const auto s = take(n);
    return std::string(reinterpret_cast<const char*>(s.data()), s.size());
  }
  std::string read_line() {
    const auto rest = data_.subspan(pos_);
    const void* nl = std::memchr(rest.data(), '\n', rest.size());
    if (!nl) fail("truncated: GLOBAL line without newline");
    const size_t len = static_cast<size_t>(static_cast<const std::byte*>(nl) - rest.data());
    std::string line = read_text(len);
    pos_ += 1;
    return line;
  }

  // ---- stack -----------------------------------------------------------------------------
  size_t floor() const { return marks_.empty() ? 0 : marks_.back(); }
  Value* pop() {
    if (stack_.size() <= floor()) fail("stack underflow");
    Value* v = stack_.back();
    stack_.pop_back();
    return v;
  }
  Value* top() {
    if (stack_.size() <= floor()) fail("stack underflow");
    return stack_.back();
  }
  void push(Value* v) { stack_.push_back(v); }
  std::vector<Value*> pop_mark() {
    if (marks_.empty()) fail("no MARK on the stack");
    const size_t mark = marks_.back();
    marks_.pop_back();
    std::vector<Value*> items(stack_.begin() + static_cast<std::ptrdiff_t>(mark), stack_.end());
    stack_.resize(mark);
    return items;
  }

  Value* make(Kind kind) {
    if (arena_.values.size() >= kMaxValues) fail("more than " + std::to_string(kMaxValues) + " objects: not a state dict");
    return arena_.make(kind);
  }
  Value* make_int(int64_t i) {
    Value* v = make(Kind::Int);
    v->integer = i;
    return v;
  }
  Value* make_tuple(std::vector<Value*> items) {
    Value* v = make(Kind::Tuple);
    v->items = std::move(items);
    return v;
  }

  // ---- memo ------------------------------------------------------------------------------
  void memo_put(uint64_t index) { memo_[index] = top(); }
  void memo_get(uint64_t index) {
    const auto it = memo_.find(index);
    if (it == memo_.end()) fail("memo index " + std::to_string(index) + " was never stored");
    push(it->second);
  }

  // ---- opcodes ---------------------------------------------------------------------------
  void step(uint8_t op) {
    switch (op) {
      case 0x80: {  // PROTO
        const uint8_t proto = read_u8();
        if (proto > 5) fail("unsupported pickle protocol " + std::to_string(proto));
        return;
      }
      case 0x95: take(8); return;  // FRAME: a length hint only
      case '(': marks_.push_back(stack_.size()); return;
      case 'N': push(make(Kind::None)); return;
      case 0x88: case 0x89: {
        Value* v = make(Kind::Bool);
        v->boolean = op == 0x88;
        push(v);
        return;
      }
      case 'J': push(make_int(static_cast<int32_t>(static_cast<uint32_t>(read_le(4))))); return;
      case 'K': push(make_int(read_u8())); return;
      case 'M': push(make_int(static_cast<int64_t>(read_le(2)))); return;
      case 0x8a: push_long(read_u8()); return;
      case 0x8b: {
        const auto n = static_cast<int32_t>(static_cast<uint32_t>(read_le(4)));
        if (n < 0) fail("LONG4 with negative length");
        push_long(static_cast<uint64_t>(n));
        return;
      }
      case 'G': {
        const auto s = take(8);
        uint64_t bits = 0;
        for (size_t i = 0; i < 8; ++i) bits = (bits << 8) | static_cast<uint8_t>(s[i]);  // big-endian
        Value* v = make(Kind::Float);
        v->real = std::bit_cast<double>(bits);
        push(v);
        return;
      }
      case 'X': push_unicode(read_le(4)); return;
      case 0x8c: push_unicode(read_u8()); return;
      case 0x8d: push_unicode(read_le(8)); return;
      case 'B': push_bytes(read_le(4)); return;
      case 'C': push_bytes(read_u8()); return;
      case 0x8e: push_bytes(read_le(8)); return;
      case ')': push(make_tuple({})); return;
      case ']': push(make(Kind::List)); return;
      case '}': push(make(Kind::Dict)); return;
      case 't': push(make_tuple(pop_mark())); return;
      case 0x85: case 0x86: case 0x87: {
        std::vector<Value*> items(static_cast<size_t>(op - 0x84));
        for (size_t i = items.size(); i-- > 0;) items[i] = pop();
        push(make_tuple(std::move(items)));
        return;
      }
      case 'l': {
        Value* v = make(Kind::List);
        v->items = pop_mark();
        push(v);
        return;
      }
      case 'd': {
        auto items = pop_mark();
        if (items.size() % 2 != 0) fail("DICT with an odd number of items");
        Value* v = make(Kind::Dict);
        v->items = std::move(items);
        push(v);
        return;
      }
      case 'a': {
        Value* item = pop();
        append_to(top(), {item});
        return;
      }
      case 'e': {
        auto items = pop_mark();
        append_to(top(), std::move(items));
        return;
      }
      case 's': {
        Value* value = pop();
        Value* key = pop();
        set_items(top(), {key, value});
        return;
      }
      case 'u': {
        auto items = pop_mark();
        if (items.size() % 2 != 0) fail("SETITEMS with an odd number of items");
        set_items(top(), std::move(items));
        return;
      }
      case '0': pop(); return;
      case 'q': memo_put(read_u8()); return;
      case 'r': memo_put(read_le(4)); return;
      case 0x94: memo_put(memo_.size()); return;
      case 'h': memo_get(read_u8()); return;
      case 'j': memo_get(read_le(4)); return;
      case 'c': {
        std::string module = read_line();
        std::string name = read_line();
        push(make_global(module, name));
        return;
      }
      case 0x93: {
        Value* name = pop();
        Value* module = pop();
        if (module->kind != Kind::Str || name->kind != Kind::Str) fail("STACK_GLOBAL needs two strings");
        push(make_global(module->text, name->text));
        return;
      }
      case 'R': {
        Value* args = pop();
        Value* callable = pop();
        push(reduce(*callable, *args));
        return;
      }
      case 'b': {
        Value* state = pop();
        build(*top(), *state);
        return;
      }
      case 'Q': {
        Value* pid = pop();
        if (!persistent_load_) fail("persistent id (BINPERSID) not expected here");
        push(persistent_load_(*pid, arena_));
        return;
      }
      default: fail("unsupported pickle opcode " + opcode_name(op));
    }
  }

  void push_long(uint64_t n) {
    const auto bytes = take(n);
    if (n <= 8) {
      uint64_t v = 0;
      for (size_t i = n; i-- > 0;) v = (v << 8) | static_cast<uint8_t>(bytes[i]);
      if (n > 0 && n < 8 && (static_cast<uint8_t>(bytes[n - 1]) & 0x80)) v |= ~uint64_t{0} << (8 * n);  // sign-extend
      push(make_int(static_cast<int64_t>(v)));
      return;
    }
    Value* v = make(Kind::BigInt);
    v->text.assign(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    push(v);
  }
  void push_unicode(uint64_t n) {
    Value* v = make(Kind::Str);
    v->text = read_text(n);
    if (!is_valid_utf8(v->text)) fail("string is not valid UTF-8");
    push(v);
  }
  void push_bytes(uint64_t n) {
    Value* v = make(Kind::Bytes);
    v->text = read_text(n);
    push(v);
  }

  void append_to(Value* list, std::vector<Value*> items) {
    if (list->kind != Kind::List) fail("APPEND(S) target is not a list");
    list->items.insert(list->items.end(), items.begin(), items.end());
  }
  void set_items(Value* dict, std::vector<Value*> items) {
    if (dict->kind != Kind::Dict) fail("SETITEM(S) target is not a dict");
    dict->items.insert(dict->items.end(), items.begin(), items.end());
  }

  Value* make_global(const std::string& module, const std::string& name) {
    const std::string full = module + "." + name;
    if (!is_allowed_global(full)) fail("global '" + full + "' is not allowed (only tensor and container types are)");
    Value* v = make(Kind::Global);
    v->text = full;
    return v;
  }

  // ---- argument checks -------------------------------------------------------------------
  const std::vector<Value*>& tuple_items(const Value& v, const std::string& what) {
    if (v.kind != Kind::Tuple) fail(what + " must be a tuple");
    return v.items;
  }
  int64_t as_int(const Value& v, const std::string& what) {
    if (v.kind == Kind::Bool) return v.boolean ? 1 : 0;
    if (v.kind != Kind::Int) fail(what + " must be an integer");
    return v.integer;
  }
  std::vector<int64_t> as_dims(const Value& v, const std::string& what) {
    const auto& items = tuple_items(v, what);
    if (items.size() > kMaxDims) fail(what + " has more than " + std::to_string(kMaxDims) + " dimensions");
    std::vector<int64_t> dims;
    for (const Value* d : items) {
      const int64_t x = as_int(*d, what + " entry");
      if (x < 0) fail(what + " entry " + std::to_string(x) + " is negative");
      dims.push_back(x);
    }
    return dims;
  }

  // ---- REDUCE: data-only stand-ins for the allowlisted callables -------------------------
  Value* reduce(const Value& callable, const Value& args) {
    if (callable.kind != Kind::Global) fail("REDUCE of something that is not a global");
    const std::string& f = callable.text;
    const auto& a = tuple_items(args, "arguments of " + f);
    if (f == "collections.OrderedDict") return reduce_ordered_dict(a);
    if (f == "torch._utils._rebuild_tensor_v2" || f == "torch._utils._rebuild_tensor") return rebuild_tensor(f, a);
    if (f == "torch._utils._rebuild_parameter") {
      if (a.size() < 2 || a[0]->kind != Kind::Tensor) fail("_rebuild_parameter needs (tensor, requires_grad, hooks)");
      return a[0];
    }
    if (f == "_codecs.encode") return reduce_codecs_encode(a);
    if (f.ends_with("multiarray._reconstruct")) return reduce_numpy_reconstruct(a);
    if (f == "numpy.dtype") return reduce_numpy_dtype(a);
    if (f.ends_with("multiarray.scalar")) return reduce_numpy_scalar(a);
    if (f == "torch.Size") {
      if (a.size() != 1) fail("torch.Size needs one tuple");
      as_dims(*a[0], "torch.Size");
      return a[0];
    }
    fail("global '" + f + "' cannot be called");
  }

  Value* reduce_ordered_dict(const std::vector<Value*>& a) {
    Value* d = make(Kind::Dict);
    if (a.empty()) return d;
    if (a.size() != 1 || a[0]->kind != Kind::List) fail("OrderedDict takes no arguments or one list of pairs");
    for (const Value* pair : a[0]->items) {
      if (pair->kind != Kind::Tuple || pair->items.size() != 2) fail("OrderedDict item is not a pair");
      d->items.push_back(pair->items[0]);
      d->items.push_back(pair->items[1]);
    }
    return d;
  }

  Value* rebuild_tensor(const std::string& f, const std::vector<Value*>& a) {
    const bool v2 = f.ends_with("_v2");
    if (v2 ? (a.size() < 6 || a.size() > 7) : a.size() != 4) fail(f + ": unexpected argument count " + std::to_string(a.size()));
    if (a[0]->kind != Kind::Storage) fail(f + ": first argument is not a storage");
    TensorRef t;
    t.storage = a[0];
    const int64_t offset = as_int(*a[1], "storage offset");
    if (offset < 0) fail("negative storage offset");
    t.offset = static_cast<uint64_t>(offset);
    t.sizes = as_dims(*a[2], "tensor size");
    t.strides = as_dims(*a[3], "tensor stride");
    if (t.sizes.size() != t.strides.size()) fail("tensor size and stride differ in length");
    Value* v = make(Kind::Tensor);
    v->index = arena_.tensors.size();
    arena_.tensors.push_back(std::move(t));
    return v;
  }

  Value* reduce_codecs_encode(const std::vector<Value*>& a) {
    if (a.size() != 2 || a[0]->kind != Kind::Str || a[1]->kind != Kind::Str ||
        (a[1]->text != "latin1" && a[1]->text != "latin-1"))
      fail("_codecs.encode is only accepted as encode(str, 'latin1')");
    // Decode the UTF-8 text to code points; each must fit one latin-1 byte.
    Value* v = make(Kind::Bytes);
    const std::string& s = a[0]->text;
    for (size_t i = 0; i < s.size();) {
      const auto c = static_cast<uint8_t>(s[i]);
      if (c < 0x80) {
        v->text.push_back(static_cast<char>(c));
        i += 1;
      } else if ((c & 0xe0) == 0xc0 && i + 1 < s.size() && (c & 0x1f) <= 0x03) {
        v->text.push_back(static_cast<char>(((c & 0x1f) << 6) | (static_cast<uint8_t>(s[i + 1]) & 0x3f)));
        i += 2;
      } else {
        fail("_codecs.encode: character outside latin-1");
      }
    }
    return v;
  }

  Value* reduce_numpy_dtype(const std::vector<Value*>& a) {
    if (a.empty() || a[0]->kind != Kind::Str) fail("numpy.dtype needs a type string");
    const auto dtype = numpy_dtype(a[0]->text);
    if (!dtype) fail("numpy dtype '" + a[0]->text + "' is not supported (numeric dtypes only)");
    Value* v = make(Kind::NpDType);
    v->index = arena_.dtypes.size();
    arena_.dtypes.push_back({*dtype, false});
    return v;
  }

  Value* reduce_numpy_reconstruct(const std::vector<Value*>& a) {
    if (a.size() != 3 || a[0]->kind != Kind::Global || a[0]->text != "numpy.ndarray")
      fail("numpy _reconstruct is only accepted for numpy.ndarray");
    Value* v = make(Kind::NdArray);
    v->index = arena_.arrays.size();
    arena_.arrays.emplace_back();
    return v;
  }

  Value* reduce_numpy_scalar(const std::vector<Value*>& a) {
    if (a.size() != 2 || a[0]->kind != Kind::NpDType || a[1]->kind != Kind::Bytes) fail("numpy scalar needs (dtype, bytes)");
    const NumpyDType& dt = arena_.dtypes[a[0]->index];
    const std::string& raw = a[1]->text;
    if (raw.size() != dtype_size(dt.dtype)) fail("numpy scalar has " + std::to_string(raw.size()) + " bytes");
    std::string le = raw;
    if (dt.big_endian) std::reverse(le.begin(), le.end());
    if (dt.dtype == DType::F64) {
      Value* v = make(Kind::Float);
      v->real = std::bit_cast<double>(load_u64(le));
      return v;
    }
    if (is_floating(dt.dtype)) {
      float f = 0;
      convert_to_f32(dt.dtype, std::as_bytes(std::span(le)), std::span(&f, 1));
      Value* v = make(Kind::Float);
      v->real = f;
      return v;
    }
    if (dt.dtype == DType::BOOL || dt.dtype == DType::U8) return make_int(static_cast<uint8_t>(le[0]));
    // Signed integers: sign-extend from the element width.
    const size_t n = le.size();
    uint64_t bits = load_u64(le);
    if (n < 8 && (static_cast<uint8_t>(le[n - 1]) & 0x80)) bits |= ~uint64_t{0} << (8 * n);
    return make_int(static_cast<int64_t>(bits));
  }
  static uint64_t load_u64(const std::string& le) {
    uint64_t v = 0;
    std::memcpy(&v, le.data(), std::min<size_t>(8, le.size()));
    return v;
  }

  // ---- BUILD -----------------------------------------------------------------------------
  void build(Value& obj, const Value& state) {
    switch (obj.kind) {
      case Kind::Dict: return;  // OrderedDict attributes (a state dict's `_metadata`): not needed
      case Kind::NpDType: return build_numpy_dtype(arena_.dtypes[obj.index], state);
      case Kind::NdArray: return build_numpy_array(arena_.arrays[obj.index], state);
      default: fail("BUILD on an unsupported object");
    }
  }

  void build_numpy_dtype(NumpyDType& dt, const Value& state) {
    const auto& s = tuple_items(state, "numpy dtype state");
    if (s.size() < 2 || s[1]->kind != Kind::Str) fail("numpy dtype state lacks a byte order");
    const std::string& order = s[1]->text;
    if (order != "<" && order != ">" && order != "|" && order != "=") fail("numpy byte order '" + order + "'");
    dt.big_endian = order == ">" && dtype_size(dt.dtype) > 1;
  }

  void build_numpy_array(NumpyArray& arr, const Value& state) {
    const auto& s = tuple_items(state, "numpy array state");
    if (s.size() != 5 || s[2]->kind != Kind::NpDType || s[3]->kind != Kind::Bool)
      fail("numpy array state is not (version, shape, dtype, fortran, data)");
    if (s[4]->kind != Kind::Bytes) fail("numpy array data is not raw bytes (object arrays are not supported)");
    arr.shape = as_dims(*s[1], "numpy shape");
    arr.dtype = arena_.dtypes[s[2]->index];
    arr.fortran_order = s[3]->boolean;
    uint64_t numel = 1;
    for (int64_t d : arr.shape) {
      if (d != 0 && numel > std::numeric_limits<uint64_t>::max() / static_cast<uint64_t>(d)) fail("numpy shape overflows");
      numel *= static_cast<uint64_t>(d);
    }
    if (numel > s[4]->text.size() || numel * dtype_size(arr.dtype.dtype) != s[4]->text.size())
      fail("numpy array data has " + std::to_string(s[4]->text.size()) + " bytes, shape needs " +
           std::to_string(numel) + " elements");
    arr.data = s[4]->text;
    arr.built = true;
  }

  std::span<const std::byte> data_;
  Arena& arena_;
  const PersistentLoader& persistent_load_;
  const std::string& source_;
  size_t pos_ = 0;
  size_t op_offset_ = 0;
  std::vector<Value*> stack_;
  std::vector<size_t> marks_;
  std::unordered_map<uint64_t, Value*> memo_;
};

}  // namespace

Result unpickle(std::span<const std::byte> data, Arena& arena, const PersistentLoader& persistent_load,
                const std::string& source) {
  return Machine(data, arena, persistent_load, source).run();
}

}  // namespace dytanvo::weights::pickle
