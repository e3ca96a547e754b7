#include <cstdio>

#include "hes/run.hpp"

int main() {
    const hes::RunOutput out = hes::run({});
    const auto& s = out.result.total;
    std::printf("consumer: hes %s, %.3f km, CO2 %.2f g/km\n", hes::version(), s.distance_km, s.co2_g / s.distance_km);
    return s.distance_km > 0 ? 0 : 1;
}
