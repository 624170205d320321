// Compiled by avr-g++ (gnu++11, no C++ standard library) for the ATmega2560 to prove that the
// primitives shared with the firmware build unchanged on the target. Run by CTest as
// AvrBuild.SharedPrimitivesCompileForAtmega2560.
#include "dsp/digest.hpp"
#include "dsp/fixed.hpp"
#include "dsp/nco.hpp"

volatile int32_t sink32;
volatile uint64_t sink64;

int main() {
  using namespace hc;
  sink32 = fx::mul_q31(sink32, INT32_C(1) << 30);
  sink32 = fx::sat32(fx::shr_round(fx::mul32x32(sink32, 3), 1));
  sink32 = static_cast<int32_t>(fx::isqrt64(static_cast<uint64_t>(sink64)));
  nco::Nco n(nco::freq_word(11000000u, 400000u), 0u);
  sink32 = nco::square_i(n.step()) + nco::square_q(n.step()) + nco::sin_q15(n.step());
  Digest d;
  d.i32(sink32);
  sink64 = d.value();
  return 0;
}
