// Strict TOML-subset reader: everything outside the subset is an error with file:line.
#include "toml.hpp"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

namespace smatwin {
namespace {

class Reader {
 public:
  Reader(const std::string& text, const std::string& file) : s_(text), file_(file) {}

  TomlDoc Run() {
    TomlDoc doc;
    doc.file = file_;
    std::string prefix;
    while (pos_ < s_.size()) {
      SkipBlank();
      if (pos_ >= s_.size()) break;
      char c = s_[pos_];
      if (c == '\n') {
        ++pos_;
        ++line_;
        continue;
      }
      if (c == '#') {
        SkipComment();
        continue;
      }
      if (c == '[') {
        ++pos_;
        if (pos_ < s_.size() && s_[pos_] == '[') Fail("arrays of tables are not supported");
        SkipBlank();
        std::string name = ReadKeyPath();
        SkipBlank();
        Expect(']');
        EndOfLine();
        for (const auto& t : doc.tables)
          if (t == name) Fail("table [" + name + "] defined twice");
        doc.tables.push_back(name);
        prefix = name + ".";
        continue;
      }
      int key_line = line_;
      std::string key = prefix + ReadKeyPath();
      SkipBlank();
      Expect('=');
      SkipBlank();
      TomlValue v = ReadValue(key);
      v.line = key_line;
      EndOfLine();
      if (doc.values.count(key)) Fail(key + ": defined twice");
      doc.values[key] = v;
    }
    return doc;
  }

 private:
  [[noreturn]] void Fail(const std::string& msg) const {
    throw std::runtime_error(file_ + ":" + std::to_string(line_) + ": " + msg);
  }
  void SkipBlank() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\r')) ++pos_;
  }
  void SkipComment() {
    while (pos_ < s_.size() && s_[pos_] != '\n') ++pos_;
  }
  // Blank, comments and newlines (inside arrays).
  void SkipSpaceAndNewlines() {
    for (;;) {
      SkipBlank();
      if (pos_ < s_.size() && s_[pos_] == '#') SkipComment();
      if (pos_ < s_.size() && s_[pos_] == '\n') {
        ++pos_;
        ++line_;
        continue;
      }
      return;
    }
  }
  void Expect(char c) {
    if (pos_ >= s_.size() || s_[pos_] != c) Fail(std::string("expected '") + c + "'");
    ++pos_;
  }
  void EndOfLine() {
    SkipBlank();
    if (pos_ < s_.size() && s_[pos_] == '#') SkipComment();
    if (pos_ < s_.size() && s_[pos_] != '\n') Fail("unexpected text after value");
  }
  std::string ReadBareKey() {
    size_t start = pos_;
    while (pos_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[pos_])) ||
                                s_[pos_] == '_' || s_[pos_] == '-'))
      ++pos_;
    if (pos_ == start) Fail("expected a key (letters, digits, '_' or '-')");
    return s_.substr(start, pos_ - start);
  }
  std::string ReadKeyPath() {
    std::string k = ReadBareKey();
    while (pos_ < s_.size() && s_[pos_] == '.') {
      ++pos_;
      k += "." + ReadBareKey();
    }
    return k;
  }
  TomlValue ReadValue(const std::string& key) {
    if (pos_ >= s_.size() || s_[pos_] == '\n') Fail(key + ": missing value");
    char c = s_[pos_];
    TomlValue v;
    v.line = line_;
    if (c == '"') {
      v.kind = TomlValue::Kind::kString;
      v.str = ReadString(key);
    } else if (c == '[') {
      ++pos_;
      v.kind = TomlValue::Kind::kArray;
      SkipSpaceAndNewlines();
      while (pos_ < s_.size() && s_[pos_] != ']') {
        if (s_[pos_] == '[') Fail(key + ": nested arrays are not supported");
        v.items.push_back(ReadValue(key));
        SkipSpaceAndNewlines();
        if (pos_ < s_.size() && s_[pos_] == ',') {
          ++pos_;
          SkipSpaceAndNewlines();
        } else if (pos_ < s_.size() && s_[pos_] != ']') {
          Fail(key + ": expected ',' or ']' in array");
        }
      }
      Expect(']');
    } else if (s_.compare(pos_, 4, "true") == 0) {
      pos_ += 4;
      v.kind = TomlValue::Kind::kBool;
      v.boolean = true;
    } else if (s_.compare(pos_, 5, "false") == 0) {
      pos_ += 5;
      v.kind = TomlValue::Kind::kBool;
      v.boolean = false;
    } else if (c == '{') {
      Fail(key + ": inline tables are not supported");
    } else {
      size_t start = pos_;
      while (pos_ < s_.size() &&
             (std::isalnum(static_cast<unsigned char>(s_[pos_])) || s_[pos_] == '.' ||
              s_[pos_] == '-' || s_[pos_] == '+' || s_[pos_] == '_'))
        ++pos_;
      std::string tok = s_.substr(start, pos_ - start);
      std::string clean;
      for (char ch : tok)
        if (ch != '_') clean += ch;
      char* end = nullptr;
      v.num = std::strtod(clean.c_str(), &end);
      if (clean.empty() || end != clean.c_str() + clean.size())
        Fail(key + ": expected a value (string, number, true/false or array), got '" + tok + "'");
      v.kind = TomlValue::Kind::kNumber;
      // strtod also reads nan and inf: never integers (a NaN passes every range check, and
      // converting it to int is undefined; found by fuzz_scene, fuzz/regressions/scene).
      v.is_integer = std::isfinite(v.num) && clean.find_first_of(".eE") == std::string::npos;
    }
    return v;
  }
  std::string ReadString(const std::string& key) {
    Expect('"');
    std::string out;
    while (pos_ < s_.size() && s_[pos_] != '"') {
      char c = s_[pos_++];
      if (c == '\n') Fail(key + ": unterminated string");
      if (c == '\\') {
        if (pos_ >= s_.size()) Fail(key + ": unterminated string");
        char e = s_[pos_++];
        switch (e) {
          case '"':
            out += '"';
            break;
          case '\\':
            out += '\\';
            break;
          case 'n':
            out += '\n';
            break;
          case 't':
            out += '\t';
            break;
          default:
            Fail(key + ": unsupported escape \\" + std::string(1, e));
        }
      } else {
        out += c;
      }
    }
    Expect('"');
    return out;
  }

  const std::string& s_;
  std::string file_;
  size_t pos_ = 0;
  int line_ = 1;
};

}  // namespace

TomlDoc ParseToml(const std::string& text, const std::string& file) {
  Reader r(text, file);
  return r.Run();
}

}  // namespace smatwin
