#include "algo/core/result.hpp"

namespace magpie {

const char* err_name(Err e) {
  switch (e) {
    case Err::ok: return "ok";
    case Err::syntax: return "syntax";
    case Err::unknown_command: return "unknown_command";
    case Err::bad_argument: return "bad_argument";
    case Err::out_of_range: return "out_of_range";
    case Err::busy: return "busy";
    case Err::estopped: return "estopped";
    case Err::pool_exhausted: return "pool_exhausted";
    case Err::io: return "io";
    case Err::corrupt_data: return "corrupt_data";
    case Err::not_found: return "not_found";
    case Err::hardware: return "hardware";
    case Err::timeout: return "timeout";
    case Err::no_texture: return "no_texture";
    case Err::too_few_views: return "too_few_views";
    case Err::infeasible: return "infeasible";
    case Err::line_too_long: return "line_too_long";
    case Err::config: return "config";
    case Err::internal: return "internal";
  }
  return "unknown";
}

}  // namespace magpie
