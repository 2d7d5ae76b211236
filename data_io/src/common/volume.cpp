#include "respira/data_io/volume.h"

namespace respira::data_io {

const char* AffineSourceToString(AffineSource s) {
  switch (s) {
    case AffineSource::kSform:
      return "sform";
    case AffineSource::kQform:
      return "qform";
    case AffineSource::kNone:
      return "none";
  }
  return "none";
}

}  // namespace respira::data_io
