// SPDX-License-Identifier: Apache-2.0
/// @file Fuzz target: CSV text (testset.csv) -> parse_csv, then every record written back with
/// csv_line must split into the same fields. Only spvloc::error is a clean rejection.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include <spvloc/io/csv.hpp>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    try {
        const spvloc::io::CsvTable table = spvloc::io::parse_csv(
            std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.csv");
        for (const auto& row : table.rows) {
            std::string line = spvloc::io::csv_line(row.fields);
            line.pop_back(); // the '\n'
            if (spvloc::io::split_csv_line(line, "fuzz.csv", row.line) != row.fields)
                __builtin_trap();
        }
    } catch (const spvloc::error&) {
    }
    return 0;
}
