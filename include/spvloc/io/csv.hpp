// SPDX-License-Identifier: Apache-2.0
/// @file Comma-separated tables (RFC 4180 quoting, one record per line), as the test-set CSV
/// of the reference (`dataset_info.csv`) is stored. Errors name the file and the line.
#pragma once

#include <cstddef>
#include <filesystem>
#include <fstream>
#include <span>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <spvloc/core/error.hpp>

namespace spvloc::io {

/// One record of a CSV file with the 1-based line number it was read from.
struct CsvRow {
    std::size_t line = 0;
    std::vector<std::string> fields;
};

/// A CSV file: the header (first record) and the data records after it. Blank lines are
/// skipped.
struct CsvTable {
    std::vector<std::string> header;
    std::vector<CsvRow> rows;
};

/// Splits one CSV line into fields. A field may be quoted ("a,b"; a doubled quote is a literal
/// quote); quoted fields cannot span lines. Throws format_error naming `source` and `line`
/// for an unterminated quote or text after a closing quote.
[[nodiscard]] inline std::vector<std::string>
split_csv_line(std::string_view text, const std::string& source, std::size_t line) {
    std::vector<std::string> fields;
    std::string field;
    std::size_t i = 0;
    const auto fail = [&](const std::string& why) {
        throw format_error(source + " line " + std::to_string(line) + ": " + why);
    };
    while (true) {
        field.clear();
        if (i < text.size() && text[i] == '"') {
            ++i;
            while (true) {
                if (i >= text.size())
                    fail("unterminated quoted field");
                if (text[i] == '"') {
                    if (i + 1 < text.size() && text[i + 1] == '"') {
                        field += '"';
                        i += 2;
                        continue;
                    }
                    ++i;
                    break;
                }
                field += text[i++];
            }
            if (i < text.size() && text[i] != ',')
                fail("unexpected text after a closing quote in field " +
                     std::to_string(fields.size() + 1));
        } else {
            while (i < text.size() && text[i] != ',')
                field += text[i++];
        }
        fields.push_back(field);
        if (i >= text.size())
            break;
        ++i; // the comma
    }
    return fields;
}

/// Parses CSV text (LF or CRLF line ends, optional UTF-8 byte-order mark). `source` names the
/// file in errors. Throws format_error for an empty text or a malformed line.
[[nodiscard]] inline CsvTable parse_csv(std::string_view text, const std::string& source) {
    if (text.substr(0, 3) == "\xEF\xBB\xBF")
        text.remove_prefix(3);
    CsvTable table;
    bool have_header = false;
    std::size_t line = 0;
    std::size_t start = 0;
    while (start < text.size()) {
        std::size_t end = text.find('\n', start);
        if (end == std::string_view::npos)
            end = text.size();
        std::string_view record = text.substr(start, end - start);
        start = end + 1;
        ++line;
        if (!record.empty() && record.back() == '\r')
            record.remove_suffix(1);
        if (record.find_first_not_of(" \t") == std::string_view::npos)
            continue;
        std::vector<std::string> fields = split_csv_line(record, source, line);
        if (!have_header) {
            table.header = std::move(fields);
            have_header = true;
        } else {
            table.rows.push_back({line, std::move(fields)});
        }
    }
    if (!have_header)
        throw format_error(source + ": empty CSV file (no header line)");
    return table;
}

/// Reads and parses a CSV file. Throws io_error naming the file when it cannot be read and
/// format_error as parse_csv.
[[nodiscard]] inline CsvTable read_csv(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in)
        throw io_error(path.string() + ": cannot open CSV file");
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad())
        throw io_error(path.string() + ": cannot read CSV file");
    return parse_csv(text.str(), path.string());
}

/// A field as written to CSV: quoted (with doubled quotes) when it holds a comma, a quote, a
/// line break or leading/trailing spaces, verbatim otherwise.
[[nodiscard]] inline std::string csv_field(std::string_view value) {
    const bool quote = value.find_first_of(",\"\r\n") != std::string_view::npos ||
                       (!value.empty() && (value.front() == ' ' || value.back() == ' '));
    if (!quote)
        return std::string(value);
    std::string out = "\"";
    for (char c : value) {
        if (c == '"')
            out += '"';
        out += c;
    }
    return out + '"';
}

/// One CSV line (with its trailing '\n') of the given fields.
[[nodiscard]] inline std::string csv_line(std::span<const std::string> fields) {
    std::string out;
    for (std::size_t i = 0; i < fields.size(); ++i) {
        if (i)
            out += ',';
        out += csv_field(fields[i]);
    }
    return out + '\n';
}

} // namespace spvloc::io
