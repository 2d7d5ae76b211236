// Reading NIfTI voxel data: from files through nifticlib's znzlib (plain or
// gzip), or from memory (plain, or gzip through zlib). The header is always
// validated first (ParseNiftiHeader); the voxel buffer is sized from the
// validated header only, and for compressed streams it grows with the data
// that actually arrives.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>

#define HAVE_ZLIB 1
#include <znzlib.h>
#include <zlib.h>

#include "nifti/nifti_internal.h"
#include "respira/data_io/error.h"
#include "respira/data_io/nifti.h"

namespace respira::data_io {
namespace nifti_internal {

namespace {
// Unsigned integer of the same size, for byte swapping.
template <size_t N> struct UInt;
template <> struct UInt<1> { using T = uint8_t; static T Swap(T v) { return v; } };
template <> struct UInt<2> { using T = uint16_t; static T Swap(T v) { return __builtin_bswap16(v); } };
template <> struct UInt<4> { using T = uint32_t; static T Swap(T v) { return __builtin_bswap32(v); } };
template <> struct UInt<8> { using T = uint64_t; static T Swap(T v) { return __builtin_bswap64(v); } };

template <typename T, bool kSwap>
inline T Load(const uint8_t* p) {
  using U = UInt<sizeof(T)>;
  typename U::T u;
  std::memcpy(&u, p, sizeof(T));
  if (kSwap) u = U::Swap(u);
  T v;
  std::memcpy(&v, &u, sizeof(T));
  return v;
}

// The byte order is a template parameter so that the inner loop has no
// branch on it and vectorises; NaN is detected as v != v.
template <typename T, bool kSwap>
void DecodeAs(const uint8_t* src, size_t count, bool scale, double slope, double inter, float* out,
              double* sum, int64_t* nan_count) {
  double s = 0.0;
  int64_t nans = 0;
  for (size_t i = 0; i < count; ++i) {
    double v = static_cast<double>(Load<T, kSwap>(src + i * sizeof(T)));
    if (scale) v = v * slope + inter;
    out[i] = static_cast<float>(v);
    const bool nan = v != v;
    nans += nan;
    s += nan ? 0.0 : v;
  }
  *sum += s;
  *nan_count += nans;
}

// float32 without scaling is copied bit for bit (NaN payloads included).
template <bool kSwap>
void DecodeFloat32Exact(const uint8_t* src, size_t count, float* out, double* sum, int64_t* nan_count) {
  double s = 0.0;
  int64_t nans = 0;
  for (size_t i = 0; i < count; ++i) {
    const float v = Load<float, kSwap>(src + 4 * i);
    out[i] = v;
    const bool nan = v != v;
    nans += nan;
    s += nan ? 0.0 : static_cast<double>(v);
  }
  *sum += s;
  *nan_count += nans;
}

template <bool kSwap>
void DecodeVoxelsOrder(const uint8_t* src, size_t count, const NiftiHeaderInfo& h, float* out, double* sum,
                       int64_t* nan_count) {
  const bool sc = h.scaling_applied;
  const double m = h.scl_slope, b = h.scl_inter;
  switch (h.datatype) {
    case 2: DecodeAs<uint8_t, kSwap>(src, count, sc, m, b, out, sum, nan_count); break;
    case 256: DecodeAs<int8_t, kSwap>(src, count, sc, m, b, out, sum, nan_count); break;
    case 4: DecodeAs<int16_t, kSwap>(src, count, sc, m, b, out, sum, nan_count); break;
    case 512: DecodeAs<uint16_t, kSwap>(src, count, sc, m, b, out, sum, nan_count); break;
    case 8: DecodeAs<int32_t, kSwap>(src, count, sc, m, b, out, sum, nan_count); break;
    case 768: DecodeAs<uint32_t, kSwap>(src, count, sc, m, b, out, sum, nan_count); break;
    case 1024: DecodeAs<int64_t, kSwap>(src, count, sc, m, b, out, sum, nan_count); break;
    case 1280: DecodeAs<uint64_t, kSwap>(src, count, sc, m, b, out, sum, nan_count); break;
    case 16:
      if (sc)
        DecodeAs<float, kSwap>(src, count, sc, m, b, out, sum, nan_count);
      else
        DecodeFloat32Exact<kSwap>(src, count, out, sum, nan_count);
      break;
    case 64: DecodeAs<double, kSwap>(src, count, sc, m, b, out, sum, nan_count); break;
    default:
      // ParseNiftiHeader rejects every other code before we get here.
      throw IoError("", "datatype", "internal: no decoder for code " + std::to_string(h.datatype));
  }
}
}  // namespace

void DecodeVoxels(const uint8_t* src, size_t count, const NiftiHeaderInfo& h, bool swap, float* out,
                  double* sum, int64_t* nan_count) {
  if (swap)
    DecodeVoxelsOrder<true>(src, count, h, out, sum, nan_count);
  else
    DecodeVoxelsOrder<false>(src, count, h, out, sum, nan_count);
}

}  // namespace nifti_internal

namespace {
using namespace nifti_internal;
namespace fs = std::filesystem;

// A sequential stream of bytes. Read returns fewer than n only at the end.
class ByteSource {
 public:
  virtual ~ByteSource() = default;
  virtual size_t Read(uint8_t* buf, size_t n) = 0;
};

class ZnzSource : public ByteSource {
 public:
  ZnzSource(const std::string& path, bool gz) : path_(path) {
    fp_ = znzopen(path.c_str(), "rb", gz ? 1 : 0);
    if (znz_isnull(fp_)) throw IoError(path, "", std::string("cannot open: ") + std::strerror(errno));
    // zlib's default 8 KiB input buffer makes inflate call read(2) far too
    // often; 256 KiB is what gzip-heavy readers use.
    if (fp_->zfptr != nullptr) gzbuffer(fp_->zfptr, 1u << 18);
  }
  ~ZnzSource() override {
    if (!znz_isnull(fp_)) znzclose(fp_);
  }
  ZnzSource(const ZnzSource&) = delete;
  ZnzSource& operator=(const ZnzSource&) = delete;
  size_t Read(uint8_t* buf, size_t n) override {
    size_t done = 0;
    while (done < n) {
      // znzread takes int-sized chunks for gzip: stay well below INT_MAX.
      const size_t want = std::min<size_t>(n - done, size_t(1) << 24);
      const size_t got = znzread(buf + done, 1, want, fp_);
      // znzread passes gzread's -1 (corrupt or truncated stream) on as size_t.
      if (got > want)
        throw IoError(path_, "gzip", "corrupt or truncated compressed data after " +
                                         std::to_string(total_ + done) + " uncompressed bytes");
      if (got == 0) break;
      done += got;
    }
    total_ += done;
    return done;
  }

 private:
  std::string path_;
  uint64_t total_ = 0;
  znzFile fp_ = nullptr;
};

class MemorySource : public ByteSource {
 public:
  MemorySource(const uint8_t* p, size_t n) : p_(p), n_(n) {}
  size_t Read(uint8_t* buf, size_t n) override {
    const size_t k = std::min(n, n_ - pos_);
    if (k > 0) std::memcpy(buf, p_ + pos_, k);
    pos_ += k;
    return k;
  }

 private:
  const uint8_t* p_;
  size_t n_;
  size_t pos_ = 0;
};

// gzip (possibly several concatenated members) inflated from memory.
class MemoryGzSource : public ByteSource {
 public:
  MemoryGzSource(const uint8_t* p, size_t n, const std::string& name) : name_(name) {
    std::memset(&z_, 0, sizeof z_);
    if (inflateInit2(&z_, 16 + MAX_WBITS) != Z_OK) throw IoError(name, "gzip", "cannot initialise zlib");
    z_.next_in = const_cast<Bytef*>(p);
    rest_ = n;  // fed to zlib in pieces of at most 1 GiB (avail_in is 32-bit)
    Feed();
  }
  ~MemoryGzSource() override { inflateEnd(&z_); }
  MemoryGzSource(const MemoryGzSource&) = delete;
  MemoryGzSource& operator=(const MemoryGzSource&) = delete;
  size_t Read(uint8_t* buf, size_t n) override {
    size_t done = 0;
    while (done < n && !finished_) {
      const size_t want = std::min<size_t>(n - done, 1u << 30);
      z_.next_out = buf + done;
      z_.avail_out = static_cast<uInt>(want);
      const int rc = inflate(&z_, Z_NO_FLUSH);
      done += want - z_.avail_out;
      if (z_.avail_in == 0) Feed();
      if (rc == Z_STREAM_END) {
        // Another gzip member may follow.
        if (z_.avail_in == 0 || z_.next_in == nullptr) {
          finished_ = true;
        } else if (inflateReset(&z_) != Z_OK) {
          throw IoError(name_, "gzip", "cannot restart zlib");
        }
      } else if (rc == Z_BUF_ERROR) {
        if (z_.avail_in == 0) finished_ = true;  // input exhausted: truncated stream
      } else if (rc != Z_OK) {
        throw IoError(name_, "gzip", std::string("corrupt compressed data: ") + (z_.msg ? z_.msg : "zlib error"));
      }
    }
    return done;
  }

 private:
  void Feed() {
    const size_t k = std::min<size_t>(rest_, 1u << 30);
    z_.avail_in = static_cast<uInt>(k);
    rest_ -= k;
  }
  std::string name_;
  z_stream z_;
  size_t rest_ = 0;
  bool finished_ = false;
};

bool IsGzipFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char m[2] = {0, 0};
  in.read(reinterpret_cast<char*>(m), 2);
  return in.gcount() == 2 && m[0] == 0x1f && m[1] == 0x8b;
}

void RequireRegularFile(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError(path, "", "no such file");
  if (fs::is_directory(path, ec)) throw IoError(path, "", "is a directory, expected a NIfTI file");
}

uint64_t FileSize(const std::string& path) {
  std::error_code ec;
  const auto n = fs::file_size(path, ec);
  if (ec) throw IoError(path, "", "cannot determine file size: " + ec.message());
  return n;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Replaces a trailing extension `from` (matched case-insensitively) by `to`,
// keeping the case of the original (".IMG" -> ".HDR").
std::string SwapExtension(const std::string& path, size_t from_len, const std::string& to) {
  const std::string stem = path.substr(0, path.size() - from_len);
  const std::string old = path.substr(path.size() - from_len);
  const bool upper = !old.empty() && std::isupper(static_cast<unsigned char>(old.back()));
  std::string t = to;
  if (upper)
    for (char& c : t) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return stem + t;
}

// For a pair file name (.hdr/.img, optionally .gz), the candidates for the
// other member, in order of preference.
std::vector<std::string> PartnerCandidates(const std::string& path, const std::string& from, const std::string& to) {
  const std::string l = Lower(path);
  std::vector<std::string> c;
  if (EndsWith(l, from + ".gz")) {
    c.push_back(SwapExtension(path, from.size() + 3, to + ".gz"));
    c.push_back(SwapExtension(path, from.size() + 3, to));
  } else if (EndsWith(l, from)) {
    c.push_back(SwapExtension(path, from.size(), to));
    c.push_back(SwapExtension(path, from.size(), to + ".gz"));
  }
  return c;
}

std::string FirstExisting(const std::vector<std::string>& candidates) {
  std::error_code ec;
  for (const auto& c : candidates)
    if (fs::is_regular_file(c, ec)) return c;
  return {};
}


// Reads exactly the header: 348 bytes, or 540 when sizeof_hdr (either byte
// order) says NIfTI-2, so that the stream stops where extensions/data begin.
// Returns the bytes read (fewer at end of input; ParseNiftiHeader reports it).
size_t ReadHeaderBytes(ByteSource& src, uint8_t (&hb)[kNifti2HeaderBytes]) {
  size_t got = src.Read(hb, kNifti1HeaderBytes);
  if (got < 4) return got;
  uint32_t s;
  std::memcpy(&s, hb, 4);
  if (got == kNifti1HeaderBytes && (s == kNifti2HeaderBytes || __builtin_bswap32(s) == kNifti2HeaderBytes))
    got += src.Read(hb + kNifti1HeaderBytes, kNifti2HeaderBytes - kNifti1HeaderBytes);
  return got;
}

void Skip(ByteSource& src, uint64_t n, const std::string& name, uint64_t offset) {
  uint8_t buf[1 << 14];
  uint64_t left = n;
  while (left > 0) {
    const size_t want = static_cast<size_t>(std::min<uint64_t>(left, sizeof buf));
    const size_t got = src.Read(buf, want);
    if (got == 0)
      throw IoError(name, "vox_offset", "the data should start at byte " + std::to_string(offset) +
                                            " but the file ends before it");
    left -= got;
  }
}

// deflate cannot expand its input more than 1032-fold (a 258-byte match costs
// at least 2 bits), so a gzip stream of n bytes never inflates to more than
// about 1032 n. A header claiming more than that is forged or belongs to
// another file; it is rejected before anything is reserved.
void CheckDeflateBound(uint64_t compressed_bytes, const NiftiHeaderInfo& h, const std::string& name) {
  const uint64_t need = static_cast<uint64_t>(h.vox_offset) + h.data_bytes;
  const long double bound = 1040.0L * static_cast<long double>(compressed_bytes) + 65536.0L;
  if (static_cast<long double>(need) > bound)
    throw IoError(name, "dim",
                  "the header needs " + std::to_string(need) + " uncompressed bytes, but a gzip stream of " +
                      std::to_string(compressed_bytes) +
                      " bytes cannot inflate to more than about 1032 times its size: truncated or forged file");
}

// Reads h.data_bytes bytes of voxels from `src` into the result. Capacity for
// the validated voxel count is reserved up front (address space only); pages
// are touched, i.e. memory actually used, only as decoded data arrives, so a
// short or forged stream costs what it delivers.
void ReadVoxels(ByteSource& src, const NiftiHeaderInfo& h, const std::string& name,
                const std::function<void(uint64_t, uint64_t)>& progress, NiftiReadResult* out) {
  const uint64_t nvox = static_cast<uint64_t>(h.VoxelCount());
  const size_t bpv = static_cast<size_t>(h.bytes_per_voxel);
  const bool swap = (h.byte_order == NiftiByteOrder::kLittleEndian) != HostIsLittleEndian();
  std::vector<float>& data = out->volume.data;
  data.clear();
  try {
    data.reserve(static_cast<size_t>(nvox));
  } catch (const std::exception&) {
    throw IoError(name, "data", "cannot allocate " + std::to_string(nvox * 4) + " bytes for the voxels");
  }
  constexpr size_t kChunkBytes = size_t(1) << 20;  // a multiple of every voxel size
  const size_t chunk_vox = static_cast<size_t>(std::min<uint64_t>(nvox, kChunkBytes / bpv));
  std::vector<uint8_t> buf(chunk_vox * bpv);
  std::vector<float> decoded(chunk_vox);
  uint64_t done_vox = 0;
  while (done_vox < nvox) {
    const size_t want_vox = static_cast<size_t>(std::min<uint64_t>(nvox - done_vox, chunk_vox));
    const size_t want = want_vox * bpv;
    const size_t got = src.Read(buf.data(), want);
    if (got < want)
      throw IoError(name, "data",
                    "truncated: the header needs " + std::to_string(h.data_bytes) + " bytes of voxels from byte " +
                        std::to_string(h.vox_offset) + ", the file holds " +
                        std::to_string(done_vox * bpv + got) + " (expected " +
                        std::to_string(static_cast<uint64_t>(h.vox_offset) + h.data_bytes) +
                        " bytes in all, uncompressed)");
    DecodeVoxels(buf.data(), want_vox, h, swap, decoded.data(), &out->scaled_sum, &out->nan_count);
    data.insert(data.end(), decoded.begin(), decoded.begin() + static_cast<std::ptrdiff_t>(want_vox));
    done_vox += want_vox;
    if (progress) progress(done_vox * bpv, nvox * bpv);
  }
}

void FillVolume(const NiftiHeaderInfo& h, Volume* v) {
  v->dims = h.dims;
  v->T_ras_from_voxel = h.T_ras_from_voxel;
  v->affine_source = h.affine_source;
  v->voxel_size_m = h.voxel_size_m;
  v->frame_interval_s = h.frame_interval_s;
  v->datatype = h.datatype;
}

// Header of a file: its validated info plus where the data lives.
struct Located {
  NiftiHeaderInfo header;
  std::string data_path;  // the file holding the voxels
  bool data_gz = false;
  uint64_t consumed = 0;  // header bytes already read from the header stream
};

Located LocateAndParse(const std::string& path, const NiftiReadOptions& options,
                       std::unique_ptr<ByteSource>* header_stream) {
  RequireRegularFile(path);
  std::string header_path = path;
  const std::string l = Lower(path);
  if (EndsWith(l, ".img") || EndsWith(l, ".img.gz")) {
    header_path = FirstExisting(PartnerCandidates(path, ".img", ".hdr"));
    if (header_path.empty()) throw IoError(path, "", "no matching .hdr header next to this .img file");
  }
  const bool hdr_gz = IsGzipFile(header_path);
  const uint64_t hdr_file_size = FileSize(header_path);
  auto src = std::make_unique<ZnzSource>(header_path, hdr_gz);
  uint8_t hb[kNifti2HeaderBytes];
  const size_t got = ReadHeaderBytes(*src, hb);
  Located loc;
  loc.consumed = got;
  loc.header = ParseNiftiHeader(hb, got, header_path, options);
  const NiftiHeaderInfo& h = loc.header;
  if (h.single_file) {
    loc.data_path = header_path;
    loc.data_gz = hdr_gz;
  } else {
    std::string img = (header_path == path) ? "" : path;
    if (img.empty()) {
      const auto cand = PartnerCandidates(header_path, ".hdr", ".img");
      if (cand.empty())
        throw IoError(header_path, "magic",
                      "says the voxels are in a separate .img file (ni" + std::to_string(h.version) +
                          "), but this file is not named .hdr");
      img = FirstExisting(cand);
      if (img.empty()) throw IoError(header_path, "", "the image file " + cand.front() + " does not exist");
    }
    loc.data_path = img;
    loc.data_gz = IsGzipFile(img);
  }
  // Compressed data: within deflate's reach of the compressed size.
  // Uncompressed data: the file must hold vox_offset + data bytes.
  if (loc.data_gz) {
    CheckDeflateBound(h.single_file ? hdr_file_size : FileSize(loc.data_path), h, loc.data_path);
  } else {
    const uint64_t size = h.single_file ? hdr_file_size : FileSize(loc.data_path);
    const uint64_t need = static_cast<uint64_t>(h.vox_offset) + h.data_bytes;
    if (size < need)
      throw IoError(loc.data_path, "data",
                    "truncated: the header needs " + std::to_string(need) + " bytes (vox_offset " +
                        std::to_string(h.vox_offset) + " + " + std::to_string(h.data_bytes) +
                        " bytes of voxels), the file has " + std::to_string(size));
  }
  if (header_stream) {
    if (h.single_file) {
      *header_stream = std::move(src);
    } else {
      header_stream->reset();
    }
  }
  return loc;
}

}  // namespace

NiftiHeaderInfo ReadNiftiHeader(const std::string& path, const NiftiReadOptions& options) {
  return LocateAndParse(path, options, nullptr).header;
}

NiftiReadResult ReadNiftiWithInfo(const std::string& path, const NiftiReadOptions& options) {
  std::unique_ptr<ByteSource> stream;
  Located loc = LocateAndParse(path, options, &stream);
  NiftiReadResult r;
  r.header = std::move(loc.header);
  r.warnings = r.header.warnings;
  FillVolume(r.header, &r.volume);
  if (!options.read_data) return r;
  const NiftiHeaderInfo& h = r.header;
  uint64_t consumed = 0;
  if (h.single_file) {
    consumed = loc.consumed;
  } else {
    stream = std::make_unique<ZnzSource>(loc.data_path, loc.data_gz);
  }
  const uint64_t offset = static_cast<uint64_t>(h.vox_offset);
  Skip(*stream, offset - consumed, loc.data_path, offset);
  ReadVoxels(*stream, h, loc.data_path, options.progress, &r);
  return r;
}

Volume ReadNifti(const std::string& path, const NiftiReadOptions& options, std::vector<std::string>* warnings) {
  NiftiReadResult r = ReadNiftiWithInfo(path, options);
  if (warnings) warnings->insert(warnings->end(), r.warnings.begin(), r.warnings.end());
  return std::move(r.volume);
}

NiftiReadResult ReadNiftiFromMemory(const uint8_t* bytes, size_t size, const std::string& name,
                                    const NiftiReadOptions& options) {
  const bool gz = size >= 2 && bytes[0] == 0x1f && bytes[1] == 0x8b;
  std::unique_ptr<ByteSource> src;
  if (gz)
    src = std::make_unique<MemoryGzSource>(bytes, size, name);
  else
    src = std::make_unique<MemorySource>(bytes, size);
  uint8_t hb[kNifti2HeaderBytes];
  const size_t got = ReadHeaderBytes(*src, hb);
  NiftiReadResult r;
  r.header = ParseNiftiHeader(hb, got, name, options);
  const NiftiHeaderInfo& h = r.header;
  if (!h.single_file)
    throw IoError(name, "magic", "a .hdr/.img pair header; in-memory reading takes single-file images only");
  if (!gz && size < static_cast<uint64_t>(h.vox_offset) + h.data_bytes)
    throw IoError(name, "data",
                  "truncated: the header needs " + std::to_string(static_cast<uint64_t>(h.vox_offset) + h.data_bytes) +
                      " bytes (vox_offset " + std::to_string(h.vox_offset) + " + " + std::to_string(h.data_bytes) +
                      " bytes of voxels), the input has " + std::to_string(size));
  if (gz) CheckDeflateBound(size, h, name);
  r.warnings = h.warnings;
  FillVolume(h, &r.volume);
  if (!options.read_data) return r;
  const uint64_t offset = static_cast<uint64_t>(h.vox_offset);
  Skip(*src, offset - got, name, offset);
  ReadVoxels(*src, h, name, options.progress, &r);
  return r;
}

double SumIgnoringNaN(const Volume& volume) {
  double s = 0.0;
  for (float v : volume.data)
    if (!std::isnan(v)) s += static_cast<double>(v);
  return s;
}

int64_t CountNaN(const Volume& volume) {
  int64_t n = 0;
  for (float v : volume.data)
    if (std::isnan(v)) ++n;
  return n;
}

}  // namespace respira::data_io
