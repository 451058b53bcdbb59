#include "dytanvo/output/npz_io.h"

#include <zlib.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "dytanvo/input/input_error.h"
#include "dytanvo/output/flow_io.h"

namespace dytanvo {
namespace {

// Zip "stored" entries with DOS date 1980-01-01 (no time stamps: outputs depend on inputs only).
constexpr uint16_t kVersion = 20, kStored = 0, kDosDate = 0x21;

void put16(std::string& s, uint16_t v) { s.append({char(v & 0xff), char(v >> 8)}); }
void put32(std::string& s, uint32_t v) {
  put16(s, uint16_t(v & 0xffff));
  put16(s, uint16_t(v >> 16));
}

// The fields the local and central headers share, from "version needed" to the name length.
std::string common_fields(uint32_t crc, uint32_t size, size_t name_length) {
  std::string s;
  put16(s, kVersion);
  put16(s, 0);  // flags
  put16(s, kStored);
  put16(s, 0);  // time
  put16(s, kDosDate);
  put32(s, crc);
  put32(s, size);  // compressed
  put32(s, size);  // uncompressed
  put16(s, uint16_t(name_length));
  put16(s, 0);  // extra field
  return s;
}

}  // namespace

void write_npz_float32(const std::string& path, const std::vector<NpzArray>& arrays) {
  const std::string partial = path + ".partial";
  std::string central;
  uint64_t offset = 0;
  {
    std::ofstream f(partial, std::ios::binary | std::ios::trunc);
    for (const NpzArray& a : arrays) {
      int64_t count = 1;
      for (int64_t d : a.shape) count *= d;
      const std::string header = npy_header_float32(a.shape);
      const uint64_t bytes = header.size() + uint64_t(count) * sizeof(float);
      if (bytes >= 0xffffffffu || offset >= 0xffffffffu) throw InputError("'" + path + "': array '" + a.name + "' is too large for a zip");
      uLong crc = crc32(0L, reinterpret_cast<const Bytef*>(header.data()), uInt(header.size()));
      crc = crc32(crc, reinterpret_cast<const Bytef*>(a.data), uInt(count * sizeof(float)));
      const std::string name = a.name + ".npy";
      const std::string fields = common_fields(uint32_t(crc), uint32_t(bytes), name.size());
      std::string local;
      put32(local, 0x04034b50);
      local += fields + name + header;
      f.write(local.data(), std::streamsize(local.size()));
      // Little-endian hosts only (x86-64, AArch64), as write_npy_float32.
      f.write(reinterpret_cast<const char*>(a.data), std::streamsize(count * sizeof(float)));
      put32(central, 0x02014b50);
      put16(central, kVersion);  // made by
      central += fields;
      put16(central, 0);  // comment
      put16(central, 0);  // disk
      put16(central, 0);  // internal attributes
      put32(central, 0);  // external attributes
      put32(central, uint32_t(offset));
      central += name;
      offset += 4 + fields.size() + name.size() + bytes;
    }
    std::string end;
    put32(end, 0x06054b50);
    put16(end, 0);
    put16(end, 0);
    put16(end, uint16_t(arrays.size()));
    put16(end, uint16_t(arrays.size()));
    put32(end, uint32_t(central.size()));
    put32(end, uint32_t(offset));
    put16(end, 0);
    f.write(central.data(), std::streamsize(central.size()));
    f.write(end.data(), std::streamsize(end.size()));
    f.flush();
    if (!f) {
      f.close();
      std::error_code ec;
      std::filesystem::remove(partial, ec);
      throw InputError("cannot write '" + path + "'");
    }
  }
  std::error_code ec;
  std::filesystem::rename(partial, path, ec);
  if (ec) {
    std::filesystem::remove(partial, ec);
    throw InputError("cannot write '" + path + "'");
  }
}

}  // namespace dytanvo
