// sha256_hex (src/sha256.cpp) against FIPS 180-2's worked examples and against OpenSSL's
// EVP_sha256, an independent implementation, on random messages of every length from 0 to 300
// bytes (every padding case: one or two final blocks, lengths at and around 55, 56, 63, 64 mod 64).
#include <gtest/gtest.h>

#include <openssl/evp.h>

#include <random>
#include <string>

#include "rcgain/io.hpp"

namespace {

std::string openssl_sha256(const std::string& s) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EXPECT_EQ(EVP_Digest(s.data(), s.size(), md, &len, EVP_sha256(), nullptr), 1);
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned int i = 0; i < len; ++i) {
    out += hex[md[i] >> 4];
    out += hex[md[i] & 15];
  }
  return out;
}

TEST(Sha256, Fips180Examples) {
  EXPECT_EQ(rcgain::sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(rcgain::sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(rcgain::sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(rcgain::sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, AgreesWithOpenSslOnEveryLengthTo300Bytes) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int len = 0; len <= 300; ++len) {
    std::string s(len, '\0');
    for (char& c : s) c = static_cast<char>(byte(rng));
    EXPECT_EQ(rcgain::sha256_hex(s), openssl_sha256(s)) << "length " << len;
  }
}

}  // namespace
