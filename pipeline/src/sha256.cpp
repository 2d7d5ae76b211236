// SHA-256 of files and strings (fit.h) through OpenSSL's EVP interface.
#include <openssl/evp.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "respira/data_io/error.h"
#include "respira/pipeline/fit.h"

namespace respira::pipeline {

namespace {

struct Digest {
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx{EVP_MD_CTX_new(), &EVP_MD_CTX_free};
  Digest() {
    if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1)
      throw std::runtime_error("OpenSSL: no SHA-256");
  }
  void Update(const void* data, size_t n) { EVP_DigestUpdate(ctx.get(), data, n); }
  std::string Hex() {
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned int n = 0;
    EVP_DigestFinal_ex(ctx.get(), md, &n);
    static const char* kHex = "0123456789abcdef";
    std::string s;
    for (unsigned int i = 0; i < n; ++i) {
      s += kHex[md[i] >> 4];
      s += kHex[md[i] & 15];
    }
    return s;
  }
};

}  // namespace

std::string Sha256OfString(const std::string& bytes) {
  Digest d;
  d.Update(bytes.data(), bytes.size());
  return d.Hex();
}

std::string Sha256OfFile(const std::string& path) {
  std::unique_ptr<std::FILE, decltype(&std::fclose)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw data_io::IoError(path, "", "cannot open the file to hash it");
  Digest d;
  std::vector<char> buf(1 << 20);
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), f.get())) > 0) d.Update(buf.data(), n);
  if (std::ferror(f.get())) throw data_io::IoError(path, "", "read error while hashing");
  return d.Hex();
}

}  // namespace respira::pipeline
