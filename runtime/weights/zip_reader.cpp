#include "runtime/weights/zip_reader.h"

#include <algorithm>
#include <array>
#include <limits>

#include "runtime/weights/dtype.h"

namespace dytanvo::weights {
namespace {

constexpr uint32_t kLocalHeaderSig = 0x04034b50;
constexpr uint32_t kCentralHeaderSig = 0x02014b50;
constexpr uint32_t kEndOfCentralDirSig = 0x06054b50;
constexpr uint32_t kZip64EndSig = 0x06064b50;
constexpr uint32_t kZip64LocatorSig = 0x07064b50;
constexpr size_t kEndOfCentralDirSize = 22;
constexpr size_t kCentralHeaderSize = 46;
constexpr size_t kLocalHeaderSize = 30;
constexpr size_t kMaxCommentSize = 0xffff;

// Bounds-checked little-endian reads from the archive buffer.
class Reader {
 public:
  Reader(std::span<const std::byte> data, const std::string& source) : data_(data), source_(source) {}

  [[noreturn]] void fail(const std::string& what) const { throw WeightError(source_ + ": zip: " + what); }

  uint64_t le(uint64_t offset, size_t n) const {
    if (offset > data_.size() || n > data_.size() - offset) fail("record at byte " + std::to_string(offset) + " runs past the end of the file");
    uint64_t v = 0;
    for (size_t i = n; i-- > 0;) v = (v << 8) | static_cast<uint8_t>(data_[offset + i]);
    return v;
  }
  std::span<const std::byte> range(uint64_t offset, uint64_t size, const std::string& what) const {
    if (offset > data_.size() || size > data_.size() - offset)
      fail(what + " [" + std::to_string(offset) + ", +" + std::to_string(size) + ") lies outside the file of " +
           std::to_string(data_.size()) + " bytes");
    return data_.subspan(offset, size);
  }
  size_t size() const { return data_.size(); }

 private:
  std::span<const std::byte> data_;
  const std::string& source_;
};

struct CentralDirectory {
  uint64_t offset = 0;
  uint64_t size = 0;
  uint64_t count = 0;
};

uint64_t find_end_of_central_dir(const Reader& r) {
  if (r.size() < kEndOfCentralDirSize) r.fail("file too short for a zip archive");
  const uint64_t last = r.size() - kEndOfCentralDirSize;
  const uint64_t first = last > kMaxCommentSize ? last - kMaxCommentSize : 0;
  for (uint64_t pos = last + 1; pos-- > first;)
    if (r.le(pos, 4) == kEndOfCentralDirSig) return pos;
  r.fail("end-of-central-directory record not found (not a zip file, or truncated)");
}

CentralDirectory read_central_dir_location(const Reader& r) {
  const uint64_t eocd = find_end_of_central_dir(r);
  CentralDirectory cd{r.le(eocd + 16, 4), r.le(eocd + 12, 4), r.le(eocd + 10, 2)};
  if (r.le(eocd + 4, 2) != 0 || r.le(eocd + 6, 2) != 0) r.fail("multi-disk archives are not supported");
  // zip64: a locator sits right before the classic record and points at the zip64 record.
  if (eocd >= 20 && r.le(eocd - 20, 4) == kZip64LocatorSig) {
    const uint64_t rec = r.le(eocd - 20 + 8, 8);
    if (r.le(rec, 4) != kZip64EndSig) r.fail("zip64 end-of-central-directory record missing");
    cd.count = r.le(rec + 32, 8);
    cd.size = r.le(rec + 40, 8);
    cd.offset = r.le(rec + 48, 8);
  }
  r.range(cd.offset, cd.size, "central directory");
  if (cd.count > cd.size / kCentralHeaderSize) r.fail("central directory claims " + std::to_string(cd.count) + " entries, too many for its size");
  return cd;
}

// Replaces 0xffffffff placeholders by the values of the zip64 extended-information field.
void apply_zip64_extra(const Reader& r, uint64_t extra, uint64_t extra_len, uint64_t& usize, uint64_t& csize,
                       uint64_t& local_offset) {
  uint64_t pos = extra;
  const uint64_t end = extra + extra_len;
  while (pos + 4 <= end) {
    const uint64_t id = r.le(pos, 2), len = r.le(pos + 2, 2);
    if (pos + 4 + len > end) r.fail("extra field runs past its record");
    if (id == 0x0001) {
      uint64_t field = pos + 4;
      const uint64_t field_end = field + len;
      for (uint64_t* value : {&usize, &csize, &local_offset}) {
        if (*value != 0xffffffffu) continue;
        if (field + 8 > field_end) r.fail("zip64 extra field too short");
        *value = r.le(field, 8);
        field += 8;
      }
      return;
    }
    pos += 4 + len;
  }
}

ZipEntry read_entry(const Reader& r, uint64_t& pos) {
  if (r.le(pos, 4) != kCentralHeaderSig) r.fail("bad central directory header at byte " + std::to_string(pos));
  const uint64_t flags = r.le(pos + 8, 2), method = r.le(pos + 10, 2);
  const uint32_t crc = static_cast<uint32_t>(r.le(pos + 16, 4));
  uint64_t csize = r.le(pos + 20, 4), usize = r.le(pos + 24, 4);
  const uint64_t name_len = r.le(pos + 28, 2), extra_len = r.le(pos + 30, 2), comment_len = r.le(pos + 32, 2);
  uint64_t local = r.le(pos + 42, 4);
  const auto name_bytes = r.range(pos + kCentralHeaderSize, name_len, "entry name");
  ZipEntry e;
  e.name.assign(reinterpret_cast<const char*>(name_bytes.data()), name_bytes.size());
  e.crc32 = crc;
  apply_zip64_extra(r, pos + kCentralHeaderSize + name_len, extra_len, usize, csize, local);
  r.range(pos, kCentralHeaderSize + name_len + extra_len + comment_len, "central directory entry");
  pos += kCentralHeaderSize + name_len + extra_len + comment_len;

  if (flags & 0x1) r.fail("entry '" + e.name + "' is encrypted");
  if (method != 0)
    r.fail("entry '" + e.name + "' is compressed (method " + std::to_string(method) +
           "); only stored (uncompressed) entries, as written by torch.save, are supported");
  if (csize != usize) r.fail("stored entry '" + e.name + "' has different compressed and uncompressed sizes");
  if (local > r.size() || r.size() - local < kLocalHeaderSize)
    r.fail("local header of '" + e.name + "' at byte " + std::to_string(local) + " lies outside the file");
  if (r.le(local, 4) != kLocalHeaderSig) r.fail("local header of '" + e.name + "' not found at byte " + std::to_string(local));
  const uint64_t data_start = local + kLocalHeaderSize + r.le(local + 26, 2) + r.le(local + 28, 2);
  e.data = r.range(data_start, usize, "data of entry '" + e.name + "'");
  return e;
}

}  // namespace

ZipArchive ZipArchive::parse(std::span<const std::byte> data, const std::string& source) {
  const Reader r(data, source);
  const CentralDirectory cd = read_central_dir_location(r);
  ZipArchive archive;
  uint64_t pos = cd.offset;
  for (uint64_t i = 0; i < cd.count; ++i) {
    ZipEntry e = read_entry(r, pos);
    if (pos > cd.offset + cd.size) r.fail("central directory entries run past the directory");
    if (!archive.index_.emplace(e.name, archive.entries_.size()).second) r.fail("duplicate entry '" + e.name + "'");
    archive.entries_.push_back(std::move(e));
  }
  return archive;
}

const ZipEntry* ZipArchive::find(std::string_view name) const {
  const auto it = index_.find(std::string(name));
  return it == index_.end() ? nullptr : &entries_[it->second];
}

uint32_t crc32(std::span<const std::byte> data) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t c = 0xffffffffu;
  for (std::byte b : data) c = table[(c ^ static_cast<uint8_t>(b)) & 0xffu] ^ (c >> 8);
  return c ^ 0xffffffffu;
}

bool looks_like_zip(std::span<const std::byte> data) {
  return data.size() >= 4 && static_cast<uint8_t>(data[0]) == 'P' && static_cast<uint8_t>(data[1]) == 'K' &&
         static_cast<uint8_t>(data[2]) == 3 && static_cast<uint8_t>(data[3]) == 4;
}

}  // namespace dytanvo::weights
