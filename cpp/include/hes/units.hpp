// Units and physical constants, each written once. Inside the core everything is SI (m, s, kg,
// N, Nm, rad/s, W, kg/s); these convert at the edges (files, tables, summaries).
#pragma once

namespace hes {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadpsToRpm = 30.0 / kPi;  // engine speed rad/s -> rpm: always x * kRadpsToRpm
constexpr double kRpmToRadps = kPi / 30.0;  // rpm -> rad/s: always x * kRpmToRadps
constexpr double kMpsToKmh = 3.6;
constexpr double kJouleToKwh = 1.0 / 3.6e6;

constexpr double kGravity = 9.81;        // m/s2
constexpr double kAirDensity = 1.188;    // kg/m3, paper section 2.2.1
constexpr double kPassengerMassKg = 65.0;

constexpr double kCo2PerDiesel = 3.146;  // kg CO2 per kg diesel, paper section 2.2.3
constexpr double kCo2PerCng = 2.772;     // kg CO2 per kg CNG (carbon fraction 0.756)
constexpr double kCo2PerFuelVecto = 3.16;  // kg CO2 per kg fuel as VECTO 3.0.1 / 2.2 count it
constexpr double kDieselCarbonPerLitre = 707.0;  // g/L, Korean standard SW_carbon, eq. 20
constexpr double kCngDensityNormal = 0.7168;     // kg/Nm3, methane at 0 degC and 101.325 kPa

inline double rpm_from_radps(double w) { return w * kRadpsToRpm; }

}  // namespace hes
