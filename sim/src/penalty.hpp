// The C1 penalty law of every contact in the twins (ground, 3-D ground, hub and ring contact).
#pragma once

namespace smatwin {

// Normal force of a Voigt penalty and its partial derivatives.
struct Penalty {
  double N = 0;   // normal force, N (may be negative: the caller decides whether it pulls)
  double dk = 0;  // dN/d(depth), N/m
  double db = 0;  // dN/d(depth rate), N*s/m
};

// Spring k and dashpot b on the penetration `depth` (m, > 0) and its rate (m/s). Within the
// first `smooth` of penetration the spring grows quadratically and the dashpot linearly, so
// the force is C1 at first touch and Newton does not cycle there (docs/model.md, Contact).
inline Penalty SmoothPenalty(double k, double b, double smooth, double depth, double rate) {
  Penalty p;
  const double ds = smooth;
  if (depth < ds) {
    p.N = k * depth * depth / (2 * ds) + b * rate * depth / ds;
    p.dk = k * depth / ds + b * rate / ds;
    p.db = b * depth / ds;
  } else {
    p.N = k * (depth - 0.5 * ds) + b * rate;
    p.dk = k;
    p.db = b;
  }
  return p;
}

}  // namespace smatwin
