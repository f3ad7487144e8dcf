#include "pom/memory/up_axis.hpp"

#include "pom/memory/errors.hpp"

namespace pom {

UpAxis UpAxis::parse(const std::string& s) {
  UpAxis up;
  std::string a = s;
  up.sign = 1.0;
  if (!a.empty() && (a[0] == '-' || a[0] == '+')) {
    up.sign = a[0] == '-' ? -1.0 : 1.0;
    a = a.substr(1);
  }
  if (a == "x") {
    up.axis = 0;
  } else if (a == "y") {
    up.axis = 1;
  } else if (a == "z") {
    up.axis = 2;
  } else {
    throw InputError("up_axis must be x, y or z with an optional sign, got '" + s + "'");
  }
  return up;
}

}  // namespace pom
