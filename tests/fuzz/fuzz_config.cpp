// libFuzzer harness: arbitrary bytes -> nlohmann::json::parse -> sim::fromJson. No exception
// other than std::invalid_argument may escape fromJson; an accepted configuration must pass
// validate() and round-trip: fromJson(toJson(c)) gives the same toJson (every parameter).
#include "fsmc/sim/config_json.hpp"
#include "fsmc/sim/sil_config.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>

namespace {

[[noreturn]] void die(const char* what, const std::string& detail) {
    std::fprintf(stderr, "fuzz_config: %s\n  %s\n", what, detail.c_str());
    std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(data, data + size);
    } catch (const nlohmann::json::exception&) {
        return 0;  // not JSON: the CLI reports it
    }
    fsmc::sim::SilConfig c;
    try {
        c = fsmc::sim::fromJson(j);
    } catch (const std::invalid_argument&) {
        return 0;  // rejected with a sentence: fine
    } catch (const std::exception& e) {
        die("fromJson threw something other than std::invalid_argument", std::string(e.what()) + " for " + j.dump());
    }
    nlohmann::json once;
    try {
        fsmc::sim::validate(c);
        once = fsmc::sim::toJson(c);
    } catch (const std::exception& e) {
        die("an accepted configuration fails validate/toJson", std::string(e.what()) + " for " + j.dump());
    }
    fsmc::sim::SilConfig again;
    try {
        again = fsmc::sim::fromJson(once);
    } catch (const std::exception& e) {
        die("toJson of an accepted configuration is rejected by fromJson", std::string(e.what()) + " for " + once.dump());
    }
    const nlohmann::json twice = fsmc::sim::toJson(again);
    if (once != twice) die("toJson(fromJson(toJson(c))) != toJson(c)", once.dump() + "\n  vs\n  " + twice.dump());
    // Also from the text form, as a saved config.json is read back.
    const nlohmann::json reread = nlohmann::json::parse(once.dump(2));
    try {
        if (fsmc::sim::toJson(fsmc::sim::fromJson(reread)) != once) die("config.json text round-trip differs", once.dump());
    } catch (const std::invalid_argument& e) {
        die("config.json text of an accepted config is rejected", std::string(e.what()) + " for " + once.dump());
    }
    return 0;
}
