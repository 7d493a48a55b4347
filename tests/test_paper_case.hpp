// The bundled paper case, for the certificate, simulation and tuning tests.
#pragma once

#include "rcgain/certificate.hpp"
#include "test_util.hpp"

namespace rcgain::test {

inline Case paper_case() { return load_case(data_path("cases/paper.json")); }

/// Certificate options that use the case's reported constants.
inline CertifyOptions reported() {
  CertifyOptions o;
  o.source = ConstantsSource::Reported;
  return o;
}

}  // namespace rcgain::test
