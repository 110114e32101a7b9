// Incremental SHA-256 (OpenSSL's EVP interface), used for the command-stream digest.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace fsmc::sim {

class Sha256 {
public:
    Sha256();  ///< throws std::runtime_error when OpenSSL has no SHA-256
    ~Sha256();
    Sha256(const Sha256&) = delete;
    Sha256& operator=(const Sha256&) = delete;
    void update(const std::uint8_t* data, std::size_t n);
    /// The digest as 64 lowercase hex digits; the object is finished after this.
    std::string hex();

private:
    void* ctx_;
};

}  // namespace fsmc::sim
