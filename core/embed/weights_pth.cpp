// PyTorch .pth state-dict files without PyTorch: the zip container through libzip (CRC-checked)
// and a data-only pickle interpreter that understands exactly what torch.save writes for tensors
// (OrderedDict, torch._utils._rebuild_tensor_v2 with persistent-id storages) and refuses the rest.
// Nothing from the file is ever executed or imported; every size and index is checked against the
// bytes present, containers are depth-limited and cycles are broken before returning.

#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <unordered_map>
#include <vector>

#include <zip.h>

#include "core/embed/weights.h"
#include "core/embed/weights_internal.h"
#include "core/util/error.h"

namespace reef {

namespace {

// ---------------------------------------------------------------------------------------------
// Little-endian integer of n bytes at off (the pickle's and the legacy format's binary fields).
std::uint64_t le(const std::string& b, std::uint64_t off, int n) {
  std::uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[off + static_cast<std::uint64_t>(i)]);
  return v;
}

// Zip through libzip (zip64, stored or deflated entries, CRC checked while reading), over the bytes
// already in memory.

struct ZipEntry {
  zip_uint64_t index = 0, size = 0;
};

class ZipArchive {
 public:
  ZipArchive(const std::string& bytes, const std::string& what) : m_what(what) {
    zip_error_t err;
    zip_error_init(&err);
    zip_source_t* src = zip_source_buffer_create(bytes.data(), bytes.size(), 0, &err);
    if (!src) bad(zip_error_strerror(&err));
    // ZIP_CHECKCONS: the central directory must agree with the local headers.
    m_zip = zip_open_from_source(src, ZIP_RDONLY | ZIP_CHECKCONS, &err);
    if (!m_zip) {
      zip_source_free(src);
      const std::string why = zip_error_code_zip(&err) == ZIP_ER_NOZIP ? std::string("no zip directory at its end; truncated file?")
                                                                       : std::string(zip_error_strerror(&err));
      zip_error_fini(&err);
      bad(why);
    }
    zip_error_fini(&err);
    const zip_int64_t n = zip_get_num_entries(m_zip, 0);
    for (zip_int64_t i = 0; i < n; ++i) {
      zip_stat_t st;
      zip_stat_init(&st);
      if (zip_stat_index(m_zip, static_cast<zip_uint64_t>(i), 0, &st) != 0 || !(st.valid & ZIP_STAT_NAME) ||
          !(st.valid & ZIP_STAT_SIZE))
        bad("unreadable entry " + std::to_string(i));
      // A stored entry cannot be longer than the file (a forged size would otherwise ask for it).
      if ((st.valid & ZIP_STAT_COMP_METHOD) && st.comp_method == ZIP_CM_STORE && st.size > bytes.size())
        REEF_FAIL(m_what, ": truncated file (zip entry ", st.name, " runs past the end)");
      m_entries[st.name] = ZipEntry{static_cast<zip_uint64_t>(i), st.size};
    }
  }
  ~ZipArchive() {
    if (m_zip) zip_discard(m_zip);
  }
  ZipArchive(const ZipArchive&) = delete;
  ZipArchive& operator=(const ZipArchive&) = delete;

  const std::unordered_map<std::string, ZipEntry>& entries() const { return m_entries; }
  const ZipEntry* find(const std::string& name) const {
    auto it = m_entries.find(name);
    return it == m_entries.end() ? nullptr : &it->second;
  }
  // The entry's bytes; libzip checks the CRC when the entry has been read to its end.
  std::string read(const std::string& name, const ZipEntry& e) const {
    zip_file_t* f = zip_fopen_index(m_zip, e.index, 0);
    if (!f) REEF_FAIL(m_what, ": cannot read zip entry ", name, " (", zip_strerror(m_zip), ")");
    std::string data(static_cast<std::size_t>(e.size), '\0');
    std::size_t got = 0;
    std::string why;
    while (got < data.size()) {
      const zip_int64_t k = zip_fread(f, &data[got], data.size() - got);
      if (k < 0) {
        why = zip_file_strerror(f);
        break;
      }
      if (k == 0) break;
      got += static_cast<std::size_t>(k);
    }
    // Read past the end too, so that libzip reaches the end of the entry and compares the CRC.
    char extra = 0;
    if (why.empty() && got == data.size() && zip_fread(f, &extra, 1) < 0) why = zip_file_strerror(f);
    zip_error_t* fe = zip_file_get_error(f);
    const bool crc = fe && zip_error_code_zip(fe) == ZIP_ER_CRC;
    zip_fclose(f);
    if (crc) REEF_FAIL(m_what, ": corrupted file (CRC mismatch in ", name, ")");
    if (!why.empty()) REEF_FAIL(m_what, ": corrupted file (zip entry ", name, ": ", why, ")");
    if (got != data.size()) REEF_FAIL(m_what, ": truncated file (zip entry ", name, " runs past the end)");
    return data;
  }

 private:
  [[noreturn]] void bad(const std::string& msg) const { REEF_FAIL(m_what, ": not a valid PyTorch zip archive (", msg, ")"); }

  std::string m_what;
  zip_t* m_zip = nullptr;
  std::unordered_map<std::string, ZipEntry> m_entries;
};

// ---------------------------------------------------------------------------------------------
// Pickle.

struct Node;
using Ptr = std::shared_ptr<Node>;

struct Node {
  enum class Kind { None, Bool, Int, BigInt, Float, Str, Bytes, Tuple, List, Dict, Global, Storage, Tensor, Object };
  Kind kind = Kind::None;
  std::int64_t i = 0;
  double f = 0;
  std::string s;                // Str/Bytes/BigInt raw bytes; Global "module.name"; Storage key
  std::vector<Ptr> items;       // Tuple/List; Dict as key, value, key, value...; Tensor: [storage]
  std::string dtype;            // Storage
  std::int64_t numel = 0;       // Storage element count
  std::int64_t offset = 0;      // Tensor storage offset (elements)
  std::vector<std::int64_t> sizes, strides;  // Tensor
  int depth = 0;
};

const char* kindName(Node::Kind k) {
  switch (k) {
    case Node::Kind::None: return "None";
    case Node::Kind::Bool: return "bool";
    case Node::Kind::Int: case Node::Kind::BigInt: return "int";
    case Node::Kind::Float: return "float";
    case Node::Kind::Str: return "str";
    case Node::Kind::Bytes: return "bytes";
    case Node::Kind::Tuple: return "tuple";
    case Node::Kind::List: return "list";
    case Node::Kind::Dict: return "dict";
    case Node::Kind::Global: return "global";
    case Node::Kind::Storage: return "storage";
    case Node::Kind::Tensor: return "tensor";
    case Node::Kind::Object: return "object";
  }
  return "?";
}

std::string storageDtype(const std::string& global) {
  static const std::pair<const char*, const char*> kMap[] = {
      {"torch.FloatStorage", "F32"},  {"torch.DoubleStorage", "F64"}, {"torch.HalfStorage", "F16"},
      {"torch.BFloat16Storage", "BF16"}, {"torch.LongStorage", "I64"}, {"torch.IntStorage", "I32"},
      {"torch.ShortStorage", "I16"},  {"torch.CharStorage", "I8"},    {"torch.ByteStorage", "U8"},
      {"torch.BoolStorage", "BOOL"}};
  for (const auto& [k, v] : kMap)
    if (global == k) return v;
  return "";
}

// Every container made while unpickling, so that all links can be cut once the caller is done:
// no reference cycle (a list appended to itself) leaks. Declare it before the nodes' owners.
struct Arena {
  std::vector<std::weak_ptr<Node>> containers;
  ~Arena() {
    for (auto& w : containers)
      if (auto n = w.lock()) n->items.clear();
  }
};

class Unpickler {
 public:
  // Resolves a persistent id (the tuple after BINPERSID) into a Storage node.
  using PersistentLoad = std::function<Ptr(const Ptr& pid)>;

  Unpickler(Arena& arena, const std::string& b, std::uint64_t pos, std::uint64_t end, std::string what,
            PersistentLoad load)
      : m_arena(arena), m_b(b), m_pos(pos), m_end(end), m_what(std::move(what)), m_load(std::move(load)) {}

  Ptr run() {
    std::uint64_t ops = 0;
    for (;;) {
      if (++ops > 50000000) fail("too many opcodes");
      unsigned char op = byte();
      switch (op) {
        case 0x80: {  // PROTO
          unsigned v = byte();
          if (v > 5) fail("unsupported pickle protocol " + std::to_string(v));
          break;
        }
        case 0x95: take(8); break;  // FRAME (protocol 4): framing only
        case '.': {                 // STOP
          if (m_stack.size() != 1 || !m_marks.empty()) fail("malformed pickle (stack at STOP)");
          m_endPos = m_pos;
          return m_stack.back();
        }
        case '(': m_marks.push_back(m_stack.size()); break;  // MARK
        case '0': pop(); break;                              // POP
        case '1': popMark(); break;                          // POP_MARK
        case '2': push(top()); break;                        // DUP
        case 'N': push(make(Node::Kind::None)); break;
        case 0x88: case 0x89: {  // NEWTRUE / NEWFALSE
          Ptr n = make(Node::Kind::Bool);
          n->i = op == 0x88;
          push(n);
          break;
        }
        case 'J': pushInt(static_cast<std::int32_t>(static_cast<std::uint32_t>(uint(4)))); break;  // BININT
        case 'K': pushInt(static_cast<std::int64_t>(uint(1))); break;                                // BININT1
        case 'M': pushInt(static_cast<std::int64_t>(uint(2))); break;                                // BININT2
        case 0x8a: {  // LONG1
          unsigned n = byte();
          std::string raw = take(n);
          if (n <= 8) {
            std::uint64_t v = 0;
            for (int k = static_cast<int>(n) - 1; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(raw[static_cast<size_t>(k)]);
            if (n > 0 && n < 8 && (static_cast<unsigned char>(raw[n - 1]) & 0x80)) v |= ~std::uint64_t(0) << (8 * n);
            pushInt(static_cast<std::int64_t>(v));
          } else {
            Ptr b = make(Node::Kind::BigInt);
            b->s = raw;
            push(b);
          }
          break;
        }
        case 'I': {  // INT (text)
          std::string line = readLine();
          if (line == "00" || line == "01") {
            Ptr n = make(Node::Kind::Bool);
            n->i = line == "01";
            push(n);
          } else {
            pushInt(parseDecimal(line));
          }
          break;
        }
        case 'L': {  // LONG (text), e.g. "123L"
          std::string line = readLine();
          if (!line.empty() && line.back() == 'L') line.pop_back();
          pushInt(parseDecimal(line));
          break;
        }
        case 'G': {  // BINFLOAT, big-endian
          std::string raw = take(8);
          std::uint64_t v = 0;
          for (int k = 0; k < 8; ++k) v = (v << 8) | static_cast<unsigned char>(raw[static_cast<size_t>(k)]);
          Ptr n = make(Node::Kind::Float);
          std::memcpy(&n->f, &v, 8);
          push(n);
          break;
        }
        case 'X': pushStr(Node::Kind::Str, take(uint(4))); break;   // BINUNICODE
        case 0x8c: pushStr(Node::Kind::Str, take(byte())); break;   // SHORT_BINUNICODE
        case 0x8d: pushStr(Node::Kind::Str, take(uint(8))); break;  // BINUNICODE8
        case 'T': pushStr(Node::Kind::Str, take(uint(4))); break;   // BINSTRING
        case 'U': pushStr(Node::Kind::Str, take(byte())); break;    // SHORT_BINSTRING
        case 'B': pushStr(Node::Kind::Bytes, take(uint(4))); break; // BINBYTES
        case 'C': pushStr(Node::Kind::Bytes, take(byte())); break;  // SHORT_BINBYTES
        case ')': push(container(Node::Kind::Tuple)); break;        // EMPTY_TUPLE
        case ']': push(container(Node::Kind::List)); break;         // EMPTY_LIST
        case '}': push(container(Node::Kind::Dict)); break;         // EMPTY_DICT
        case 't': case 'l': case 'd': {                             // TUPLE / LIST / DICT
          std::vector<Ptr> items = popMark();
          Ptr c = container(op == 't' ? Node::Kind::Tuple : op == 'l' ? Node::Kind::List : Node::Kind::Dict);
          if (op == 'd' && items.size() % 2) fail("odd number of items for DICT");
          for (auto& it : items) addChild(c, it);
          push(c);
          break;
        }
        case 0x85: case 0x86: case 0x87: {  // TUPLE1..3
          size_t n = op - 0x84u;
          if (m_stack.size() < n + base()) fail("stack underflow");
          Ptr c = container(Node::Kind::Tuple);
          std::vector<Ptr> items(m_stack.end() - static_cast<std::ptrdiff_t>(n), m_stack.end());
          m_stack.resize(m_stack.size() - n);
          for (auto& it : items) addChild(c, it);
          push(c);
          break;
        }
        case 'a': {  // APPEND
          Ptr v = pop();
          Ptr l = top();
          if (l->kind != Node::Kind::List) fail("APPEND to a non-list");
          addChild(l, v);
          break;
        }
        case 'e': {  // APPENDS
          std::vector<Ptr> items = popMark();
          Ptr l = top();
          if (l->kind != Node::Kind::List) fail("APPENDS to a non-list");
          for (auto& it : items) addChild(l, it);
          break;
        }
        case 's': {  // SETITEM
          Ptr v = pop();
          Ptr k = pop();
          Ptr d = top();
          if (d->kind != Node::Kind::Dict) fail("SETITEM on a non-dict");
          addChild(d, k);
          addChild(d, v);
          break;
        }
        case 'u': {  // SETITEMS
          std::vector<Ptr> items = popMark();
          if (items.size() % 2) fail("odd number of items for SETITEMS");
          Ptr d = top();
          if (d->kind != Node::Kind::Dict) fail("SETITEMS on a non-dict");
          for (auto& it : items) addChild(d, it);
          break;
        }
        case 'c': {  // GLOBAL module\nname\n
          std::string module = readLine();
          std::string name = readLine();
          pushGlobal(module, name);
          break;
        }
        case 0x93: {  // STACK_GLOBAL
          Ptr name = pop();
          Ptr module = pop();
          if (name->kind != Node::Kind::Str || module->kind != Node::Kind::Str) fail("STACK_GLOBAL needs strings");
          pushGlobal(module->s, name->s);
          break;
        }
        case 'R': {  // REDUCE
          Ptr args = pop();
          Ptr fn = pop();
          push(reduce(fn, args));
          break;
        }
        case 0x81: {  // NEWOBJ
          Ptr args = pop();
          Ptr cls = pop();
          push(reduce(cls, args));
          break;
        }
        case 'b': {  // BUILD: state is ignored (OrderedDict._metadata, parameter state)
          pop();
          top();
          break;
        }
        case 'Q': {  // BINPERSID
          Ptr pid = pop();
          if (!m_load) fail("persistent id in a pickle that allows none");
          push(m_load(pid));
          break;
        }
        case 'P': {  // PERSID (text)
          fail("text persistent ids are not used by torch.save");
        }
        case 'q': memoPut(uint(1)); break;  // BINPUT
        case 'r': memoPut(uint(4)); break;  // LONG_BINPUT
        case 'p': memoPut(static_cast<std::uint64_t>(parseDecimal(readLine()))); break;  // PUT
        case 0x94: memoPut(m_memo.size()); break;  // MEMOIZE
        case 'h': memoGet(uint(1)); break;  // BINGET
        case 'j': memoGet(uint(4)); break;  // LONG_BINGET
        case 'g': memoGet(static_cast<std::uint64_t>(parseDecimal(readLine()))); break;  // GET
        default: {
          char buf[64];
          std::snprintf(buf, sizeof buf, "unsupported pickle opcode 0x%02x at byte %llu", op,
                        static_cast<unsigned long long>(m_pos - 1));
          fail(buf);
        }
      }
    }
  }

  std::uint64_t endPosition() const { return m_endPos; }

  [[noreturn]] void fail(const std::string& msg) const { REEF_FAIL(m_what, ": cannot read the pickled state dict (", msg, ")"); }

  static constexpr int kMaxDepth = 64;

 private:
  unsigned char byte() {
    if (m_pos >= m_end) fail("unexpected end of data; truncated file?");
    return static_cast<unsigned char>(m_b[m_pos++]);
  }
  std::uint64_t uint(int n) {
    if (m_end - m_pos < static_cast<std::uint64_t>(n)) fail("unexpected end of data; truncated file?");
    std::uint64_t v = le(m_b, m_pos, n);
    m_pos += static_cast<std::uint64_t>(n);
    return v;
  }
  std::string take(std::uint64_t n) {
    if (n > m_end - m_pos) fail("a length beyond the end of the data; truncated file?");
    std::string s = m_b.substr(m_pos, n);
    m_pos += n;
    return s;
  }
  std::string readLine() {
    std::uint64_t start = m_pos;
    while (m_pos < m_end && m_b[m_pos] != '\n') {
      if (m_pos - start > 4096) fail("line too long");
      ++m_pos;
    }
    if (m_pos >= m_end) fail("unterminated line; truncated file?");
    std::string s = m_b.substr(start, m_pos - start);
    ++m_pos;
    return s;
  }
  std::int64_t parseDecimal(const std::string& s) const {
    if (s.empty() || s.size() > 19) fail("bad integer literal");
    size_t i = (s[0] == '-' || s[0] == '+') ? 1 : 0;
    if (i == s.size()) fail("bad integer literal");
    std::int64_t v = 0;
    for (; i < s.size(); ++i) {
      if (s[i] < '0' || s[i] > '9') fail("bad integer literal");
      v = v * 10 + (s[i] - '0');
    }
    return s[0] == '-' ? -v : v;
  }

  Ptr make(Node::Kind k) {
    auto n = std::make_shared<Node>();
    n->kind = k;
    return n;
  }
  Ptr container(Node::Kind k) {
    Ptr n = make(k);
    if (m_arena.containers.size() > 5000000) fail("too many containers");
    m_arena.containers.push_back(n);
    return n;
  }
  void addChild(const Ptr& parent, const Ptr& child) {
    if (child->depth + 1 > kMaxDepth) fail("nesting too deep");
    if (parent->items.size() > 10000000) fail("container too large");
    parent->items.push_back(child);
    parent->depth = std::max(parent->depth, child->depth + 1);
  }
  void push(Ptr n) {
    if (m_stack.size() > 1000000) fail("stack too deep");
    m_stack.push_back(std::move(n));
  }
  void pushInt(std::int64_t v) {
    Ptr n = make(Node::Kind::Int);
    n->i = v;
    push(n);
  }
  void pushStr(Node::Kind k, std::string s) {
    Ptr n = make(k);
    n->s = std::move(s);
    push(n);
  }
  void pushGlobal(const std::string& module, const std::string& name) {
    Ptr n = make(Node::Kind::Global);
    n->s = module + "." + name;
    push(n);
  }
  size_t base() const { return m_marks.empty() ? 0 : m_marks.back(); }
  Ptr pop() {
    if (m_stack.size() <= base()) fail("stack underflow");
    Ptr n = std::move(m_stack.back());
    m_stack.pop_back();
    return n;
  }
  const Ptr& top() const {
    if (m_stack.size() <= base()) fail("stack underflow");
    return m_stack.back();
  }
  std::vector<Ptr> popMark() {
    if (m_marks.empty()) fail("no MARK");
    size_t b = m_marks.back();
    m_marks.pop_back();
    std::vector<Ptr> items(m_stack.begin() + static_cast<std::ptrdiff_t>(b), m_stack.end());
    m_stack.resize(b);
    return items;
  }
  void memoPut(std::uint64_t idx) {
    if (m_memo.size() > 10000000) fail("memo too large");
    m_memo[idx] = top();
  }
  void memoGet(std::uint64_t idx) {
    auto it = m_memo.find(idx);
    if (it == m_memo.end()) fail("memo key " + std::to_string(idx) + " not found");
    push(it->second);
  }

  std::vector<std::int64_t> intTuple(const Ptr& t, const char* what) const {
    if (t->kind != Node::Kind::Tuple) fail(std::string(what) + " is not a tuple");
    std::vector<std::int64_t> v;
    for (const auto& x : t->items) {
      if (x->kind != Node::Kind::Int) fail(std::string(what) + " holds a non-integer");
      v.push_back(x->i);
    }
    return v;
  }

  Ptr reduce(const Ptr& fn, const Ptr& args) {
    if (fn->kind != Node::Kind::Global) fail("call of a non-global");
    if (args->kind != Node::Kind::Tuple) fail("call arguments are not a tuple");
    const std::string& g = fn->s;
    const auto& a = args->items;
    if (g == "collections.OrderedDict" || g == "builtins.dict") {
      if (!a.empty()) fail(g + " with arguments");
      return container(Node::Kind::Dict);
    }
    if (g == "torch._utils._rebuild_tensor_v2" || g == "torch._utils._rebuild_tensor") {
      if (a.size() < 4) fail(g + ": too few arguments");
      if (a[0]->kind != Node::Kind::Storage) fail(g + ": first argument is not a storage");
      if (a[1]->kind != Node::Kind::Int) fail(g + ": bad storage offset");
      Ptr t = container(Node::Kind::Tensor);
      addChild(t, a[0]);
      t->offset = a[1]->i;
      t->sizes = intTuple(a[2], "tensor size");
      t->strides = intTuple(a[3], "tensor stride");
      return t;
    }
    if (g == "torch._utils._rebuild_parameter" || g == "torch._utils._rebuild_parameter_with_state") {
      if (a.empty() || a[0]->kind != Node::Kind::Tensor) fail(g + ": first argument is not a tensor");
      return a[0];
    }
    // Anything else (numpy scalars, argparse namespaces in a checkpoint, TorchScript objects) is
    // kept as an opaque value: never called, and refused later if it is where a tensor must be.
    Ptr o = container(Node::Kind::Object);
    o->s = g;
    return o;
  }

  Arena& m_arena;
  const std::string& m_b;
  std::uint64_t m_pos, m_end, m_endPos = 0;
  std::string m_what;
  PersistentLoad m_load;
  std::vector<Ptr> m_stack;
  std::vector<size_t> m_marks;
  std::unordered_map<std::uint64_t, Ptr> m_memo;
};

// Storage bytes by key: returns pointer and byte size, or throws.
using StorageBytes = std::function<std::pair<const unsigned char*, std::uint64_t>(const std::string& key, const std::string& dtype,
                                                                                  std::int64_t numel)>;

// The state dict inside the unpickled object: tensors copied out of their storages.
StateDict extract(const Ptr& root, const std::string& what, const StorageBytes& storage) {
  Ptr dict = root;
  if (dict->kind == Node::Kind::Object) {
    REEF_FAIL(what, ": holds a pickled '", dict->s, "' object, not a state dict",
              (dict->s.rfind("__torch__", 0) == 0 ? " (a TorchScript archive? save model.state_dict() instead)" : ""));
  }
  REEF_CHECK(dict->kind == Node::Kind::Dict, what, ": holds a pickled ", kindName(dict->kind), ", not a state dict");
  auto hasTensors = [](const Ptr& d) {
    for (size_t i = 1; i < d->items.size(); i += 2)
      if (d->items[i]->kind == Node::Kind::Tensor) return true;
    return false;
  };
  if (!hasTensors(dict)) {
    for (size_t i = 0; i + 1 < dict->items.size(); i += 2) {
      const Ptr& k = dict->items[i];
      const Ptr& v = dict->items[i + 1];
      if (k->kind == Node::Kind::Str && (k->s == "state_dict" || k->s == "model") && v->kind == Node::Kind::Dict &&
          hasTensors(v)) {
        dict = v;
        break;
      }
    }
  }
  StateDict sd;
  for (size_t i = 0; i + 1 < dict->items.size(); i += 2) {
    const Ptr& k = dict->items[i];
    const Ptr& v = dict->items[i + 1];
    if (v->kind != Node::Kind::Tensor) continue;  // e.g. an int "epoch" in a checkpoint
    REEF_CHECK(k->kind == Node::Kind::Str, what, ": a tensor under a non-string key");
    const std::string ctx = what + ": tensor '" + k->s + "'";
    REEF_CHECK(!v->items.empty() && v->items[0]->kind == Node::Kind::Storage, ctx, ": no storage");
    const Node& st = *v->items[0];
    const int esize = detail::dtypeSize(st.dtype);
    REEF_CHECK(esize > 0, ctx, ": unsupported storage type");
    REEF_CHECK(v->sizes.size() == v->strides.size() && v->sizes.size() <= 8, ctx, ": bad size/stride");
    WeightTensor t;
    t.dtype = st.dtype;
    t.shape = v->sizes;
    std::int64_t numel = 1, maxIndex = v->offset;
    REEF_CHECK(v->offset >= 0, ctx, ": negative storage offset");
    for (size_t d = 0; d < v->sizes.size(); ++d) {
      REEF_CHECK(v->sizes[d] >= 0 && v->sizes[d] <= (std::int64_t(1) << 31), ctx, ": bad dimension");
      REEF_CHECK(v->strides[d] >= 0 && v->strides[d] <= (std::int64_t(1) << 31), ctx, ": bad stride");
      numel *= v->sizes[d];
      REEF_CHECK(numel <= (std::int64_t(1) << 31), ctx, ": too many elements");
    }
    if (numel > 0) {
      for (size_t d = 0; d < v->sizes.size(); ++d) maxIndex += (v->sizes[d] - 1) * v->strides[d];
      REEF_CHECK(maxIndex < st.numel, ctx, ": reaches element ", maxIndex, " of a storage of ", st.numel);
    }
    auto [bytes, nbytes] = storage(st.s, st.dtype, st.numel);
    REEF_CHECK(static_cast<std::uint64_t>(st.numel) * static_cast<std::uint64_t>(esize) <= nbytes, ctx,
               ": storage ", st.s, " is shorter than its ", st.numel, " elements; truncated file?");
    t.data.resize(static_cast<size_t>(numel));
    bool contiguous = true;
    std::int64_t expect = 1;
    for (size_t d = v->sizes.size(); d-- > 0;) {
      if (v->sizes[d] != 1 && v->strides[d] != expect) contiguous = false;
      expect *= v->sizes[d];
    }
    if (contiguous && st.dtype == "F32") {
      if (numel > 0) std::memcpy(t.data.data(), bytes + v->offset * 4, static_cast<size_t>(numel) * 4);
      REEF_CHECK(sd.find(k->s) == nullptr, ctx, ": duplicate name");
      sd.set(k->s, std::move(t));
      continue;
    }
    // Strided gather in C order.
    std::vector<std::int64_t> idx(v->sizes.size(), 0);
    for (std::int64_t n = 0; n < numel; ++n) {
      std::int64_t e = v->offset;
      for (size_t d = 0; d < idx.size(); ++d) e += idx[d] * v->strides[d];
      t.data[static_cast<size_t>(n)] = detail::readElement(bytes + e * esize, st.dtype);
      for (size_t d = idx.size(); d-- > 0;) {
        if (++idx[d] < v->sizes[d]) break;
        idx[d] = 0;
      }
    }
    REEF_CHECK(sd.find(k->s) == nullptr, ctx, ": duplicate name");
    sd.set(k->s, std::move(t));
  }
  REEF_CHECK(!sd.empty(), what, ": the pickled dict holds no tensors (not a state dict)");
  detail::stripModulePrefix(sd);
  return sd;
}

// ('storage', <XStorage global>, key, location, numel[, view_metadata]) -> Storage node.
Ptr storageFromPid(const Ptr& pid, const Unpickler& u, bool legacy) {
  if (pid->kind != Node::Kind::Tuple || pid->items.size() < 5) u.fail("unknown persistent id");
  const auto& a = pid->items;
  if (a[0]->kind != Node::Kind::Str || a[0]->s != "storage") u.fail("persistent id is not a storage");
  if (a[1]->kind != Node::Kind::Global) u.fail("storage type is not a global");
  std::string dtype = storageDtype(a[1]->s);
  if (dtype.empty()) u.fail("unsupported storage type " + a[1]->s);
  if (a[2]->kind != Node::Kind::Str || a[4]->kind != Node::Kind::Int || a[4]->i < 0) u.fail("bad storage record");
  if (legacy && a.size() > 5 && a[5]->kind != Node::Kind::None) u.fail("storage views are not supported");
  auto n = std::make_shared<Node>();
  n->kind = Node::Kind::Storage;
  n->dtype = dtype;
  n->s = a[2]->s;
  n->numel = a[4]->i;
  return n;
}

}  // namespace

StateDict parseTorchZip(const std::string& bytes, const std::string& what) {
  ZipArchive zip(bytes, what);
  std::string prefix;
  const ZipEntry* pkl = nullptr;
  for (const auto& [name, e] : zip.entries()) {
    const std::string tail = "data.pkl";
    if (name.size() >= tail.size() && name.compare(name.size() - tail.size(), tail.size(), tail) == 0) {
      std::string p = name.substr(0, name.size() - tail.size());
      if (!p.empty() && p.back() != '/') continue;
      if (p.find('/') != p.size() - 1 && !p.empty()) continue;  // only "<prefix>/data.pkl" or "data.pkl"
      REEF_CHECK(!pkl, what, ": more than one data.pkl in the archive");
      pkl = &e;
      prefix = p;
    }
  }
  REEF_CHECK(pkl, what, ": a zip file without data.pkl (not a torch.save archive)");
  if (const ZipEntry* bo = zip.find(prefix + "byteorder")) {
    std::string order = zip.read(prefix + "byteorder", *bo);
    REEF_CHECK(order == "little", what, ": big-endian tensors are not supported");
  }
  std::string pickle = zip.read(prefix + "data.pkl", *pkl);
  std::unordered_map<std::string, std::string> cache;  // CRC-checked storages
  Arena arena;
  Unpickler* self = nullptr;
  Unpickler u(arena, pickle, 0, pickle.size(), what, [&](const Ptr& pid) { return storageFromPid(pid, *self, false); });
  self = &u;
  Ptr root = u.run();
  return extract(root, what, [&](const std::string& key, const std::string&, std::int64_t) {
    auto it = cache.find(key);
    if (it == cache.end()) {
      const std::string name = prefix + "data/" + key;
      const ZipEntry* e = zip.find(name);
      REEF_CHECK(e, what, ": storage ", key, " missing from the archive; truncated file?");
      it = cache.emplace(key, zip.read(name, *e)).first;
    }
    return std::make_pair(reinterpret_cast<const unsigned char*>(it->second.data()),
                          static_cast<std::uint64_t>(it->second.size()));
  });
}

StateDict parseTorchLegacy(const std::string& bytes, const std::string& what) {
  // magic number, protocol version, sys info, the object, the storage keys, then raw storages.
  std::uint64_t pos = 0;
  Arena arena;
  auto next = [&](bool persistent, Unpickler::PersistentLoad load) {
    Unpickler u(arena, bytes, pos, bytes.size(), what, persistent ? std::move(load) : Unpickler::PersistentLoad());
    Ptr v = u.run();
    pos = u.endPosition();
    return v;
  };
  Ptr magic = next(false, {});
  static const char kMagic[] = "\x6c\xfc\x9c\x46\xf9\x20\x6a\xa8\x50\x19";
  REEF_CHECK(magic->kind == Node::Kind::BigInt && magic->s == std::string(kMagic, 10), what,
             ": not a PyTorch legacy file (bad magic number)");
  Ptr version = next(false, {});
  REEF_CHECK(version->kind == Node::Kind::Int && version->i == 1001, what, ": unsupported legacy protocol version");
  Ptr sysInfo = next(false, {});
  if (sysInfo->kind == Node::Kind::Dict) {
    for (size_t i = 0; i + 1 < sysInfo->items.size(); i += 2)
      if (sysInfo->items[i]->kind == Node::Kind::Str && sysInfo->items[i]->s == "little_endian")
        REEF_CHECK(sysInfo->items[i + 1]->i == 1, what, ": big-endian tensors are not supported");
  }
  std::unordered_map<std::string, Ptr> storages;
  Unpickler probe(arena, bytes, 0, 0, what, {});
  Ptr root = next(true, [&](const Ptr& pid) {
    Ptr s = storageFromPid(pid, probe, true);
    auto it = storages.find(s->s);
    if (it != storages.end()) return it->second;
    storages.emplace(s->s, s);
    return s;
  });
  Ptr keys = next(false, {});
  REEF_CHECK(keys->kind == Node::Kind::List, what, ": bad storage key list");
  std::unordered_map<std::string, std::pair<std::uint64_t, std::uint64_t>> where;  // key -> (offset, bytes)
  for (const auto& k : keys->items) {
    REEF_CHECK(k->kind == Node::Kind::Str, what, ": bad storage key");
    auto it = storages.find(k->s);
    REEF_CHECK(it != storages.end(), what, ": unknown storage key ", k->s);
    REEF_CHECK(bytes.size() - pos >= 8, what, ": truncated file (storage ", k->s, ")");
    std::uint64_t numel = le(bytes, pos, 8);
    pos += 8;
    const std::uint64_t esize = static_cast<std::uint64_t>(detail::dtypeSize(it->second->dtype));
    REEF_CHECK(numel <= (std::uint64_t(1) << 34) && numel * esize <= bytes.size() - pos, what,
               ": truncated file (storage ", k->s, ")");
    where[k->s] = {pos, numel * esize};
    pos += numel * esize;
  }
  return extract(root, what, [&](const std::string& key, const std::string&, std::int64_t) {
    auto it = where.find(key);
    REEF_CHECK(it != where.end(), what, ": storage ", key, " missing; truncated file?");
    return std::make_pair(reinterpret_cast<const unsigned char*>(bytes.data()) + it->second.first, it->second.second);
  });
}

}  // namespace reef
