#include "runtime/text/vocabulary.hpp"

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

#include "runtime/text/stem.hpp"

namespace anim::text {

std::string Vocabulary::add_token(const std::string& s) {
  if (auto it = synonyms_.find(s); it != synonyms_.end()) return it->second;
  if (!index_.count(s)) {
    tokens_.push_back(s);
    index_[s] = static_cast<int64_t>(tokens_.size());
  }
  return s;
}

std::string Vocabulary::canonical(std::string_view word) const {
  const std::string s = stem(word);
  if (auto it = synonyms_.find(s); it != synonyms_.end()) return it->second;
  if (index_.count(s)) return s;
  return {};
}

int64_t Vocabulary::id_of_token(const std::string& t) const {
  auto it = index_.find(t);
  return it == index_.end() ? -1 : it->second;
}

int64_t Vocabulary::id_of_word(std::string_view word) const {
  const std::string c = canonical(word);
  if (c.empty()) return -1;
  return index_.at(c);
}

void Vocabulary::add_words_of(std::string_view phrase) {
  for (const auto& w : split_words(phrase)) {
    const std::string c = add_token(stem(w));
    display_.emplace(c, w);
  }
}

void Vocabulary::add_synonym(std::string_view word, std::string_view means) {
  const auto target_words = split_words(means);
  if (target_words.empty()) return;
  const std::string target = add_token(stem(target_words.front()));
  display_.emplace(target, target_words.front());
  for (const auto& w : split_words(word)) {
    const std::string s = stem(w);
    if (s == target || index_.count(s)) continue;  // never redirect a word that is a token itself
    synonyms_[s] = target;
  }
}

bool Trigger::abbreviation() const {
  if (stems.size() >= replacement.size()) return false;  // identities protect, never abbreviate
  std::vector<std::string> rest = replacement;
  for (const auto& s : stems) {
    auto it = std::find(rest.begin(), rest.end(), s);
    if (it == rest.end()) return false;
    rest.erase(it);
  }
  return true;
}

Status Vocabulary::add_action(std::string_view label, std::string_view verb,
                              const std::vector<std::string>& modifiers,
                              const std::vector<std::string>& object_words) {
  const auto vw = split_words(verb);
  if (vw.size() != 1) {
    return error(Errc::kInvalidArgument,
                 "vocabulary: action '" + std::string(label) + "' needs one verb word");
  }
  ActionConcept a;
  a.label = std::string(label);
  a.verb = add_token(stem(vw.front()));
  display_[a.verb] = vw.front();  // the verb's base form beats inflections seen in phrases
  for (const auto& m : modifiers) {
    for (const auto& w : split_words(m)) {
      a.modifiers.push_back(add_token(stem(w)));
      display_.emplace(a.modifiers.back(), w);
    }
  }
  for (const auto& m : object_words) {
    for (const auto& w : split_words(m)) {
      a.object_words.push_back(add_token(stem(w)));
      display_.emplace(a.object_words.back(), w);
    }
  }
  actions_.push_back(std::move(a));
  return Status::ok();
}

Status Vocabulary::add_style(std::string_view label, const std::vector<std::string>& words) {
  StyleConcept s;
  s.label = std::string(label);
  for (const auto& m : words) {
    for (const auto& w : split_words(m)) {
      s.words.push_back(add_token(stem(w)));
      display_.emplace(s.words.back(), w);
    }
  }
  if (s.words.empty()) {
    return error(Errc::kInvalidArgument,
                 "vocabulary: style '" + std::string(label) + "' has no words");
  }
  styles_.push_back(std::move(s));
  return Status::ok();
}

Status Vocabulary::add_trigger(std::string_view phrase, std::string_view means) {
  Trigger t;
  for (const auto& w : split_words(phrase)) t.stems.push_back(stem(w));
  for (const auto& w : split_words(means)) {
    const std::string c = canonical(w);
    if (c.empty()) {
      return error(Errc::kInvalidArgument, "vocabulary: trigger '" + std::string(phrase) +
                                               "' means unknown word '" + w + "'");
    }
    t.replacement.push_back(c);
  }
  if (t.stems.empty() || t.replacement.empty()) return Status::ok();
  // One-word identities are no-ops; longer ones protect multi-word names ("not confident")
  // from shorter triggers inside them ("confident").
  if (t.stems == t.replacement && t.stems.size() < 2) return Status::ok();
  for (const auto& old : triggers_)
    if (old.stems == t.stems) return Status::ok();  // first definition wins
  triggers_.push_back(std::move(t));
  std::stable_sort(triggers_.begin(), triggers_.end(), [](const Trigger& a, const Trigger& b) {
    return a.stems.size() > b.stems.size();
  });
  return Status::ok();
}

std::vector<std::string> Vocabulary::action_words() const {
  std::vector<std::string> out;
  std::set<std::string> seen;
  for (const auto& a : actions_) {
    if (!seen.insert(a.verb).second) continue;
    auto it = display_.find(a.verb);
    out.push_back(it != display_.end() ? it->second : a.verb);
  }
  return out;
}

std::string Vocabulary::serialize() const {
  std::ostringstream o;
  o << "# anim text vocabulary v1\n";
  for (const auto& t : tokens_) o << "token " << t << "\n";
  for (const auto& [k, v] : synonyms_) o << "syn " << k << " " << v << "\n";
  for (const auto& [k, v] : display_) o << "display " << k << " " << v << "\n";
  auto label = [](std::string l) {
    std::replace(l.begin(), l.end(), ' ', '_');
    return l;
  };
  for (const auto& t : triggers_) {
    o << "trigger";
    for (const auto& w : t.stems) o << " " << w;
    o << " =";
    for (const auto& w : t.replacement) o << " " << w;
    o << "\n";
  }
  for (const auto& a : actions_) {
    o << "action " << label(a.label) << " " << a.verb;
    for (const auto& m : a.modifiers) o << " " << m;
    o << " /";
    for (const auto& m : a.object_words) o << " " << m;
    o << "\n";
  }
  for (const auto& s : styles_) {
    o << "style " << label(s.label);
    for (const auto& w : s.words) o << " " << w;
    o << "\n";
  }
  return o.str();
}

Result<Vocabulary> Vocabulary::parse(const std::string& where, const std::string& text) {
  Vocabulary v;
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  auto bad = [&](const std::string& why) {
    return error(Errc::kParseError, where + ":" + std::to_string(lineno) + ": " + why);
  };
  bool header = false;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.rfind("# anim text vocabulary v1", 0) == 0) header = true;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string kind;
    ls >> kind;
    std::vector<std::string> f;
    for (std::string w; ls >> w;) f.push_back(w);
    auto known = [&v](const std::string& t) { return v.index_.count(t) > 0; };
    auto unlabel = [](std::string l) {
      std::replace(l.begin(), l.end(), '_', ' ');
      return l;
    };
    if (kind == "token") {
      if (f.size() != 1) return bad("'token' needs exactly one word");
      if (known(f[0])) return bad("duplicate token '" + f[0] + "'");
      v.tokens_.push_back(f[0]);
      v.index_[f[0]] = static_cast<int64_t>(v.tokens_.size());
    } else if (kind == "syn" || kind == "display") {
      if (f.size() != 2) return bad("'" + kind + "' needs two words");
      if (!known(f[1]) && kind == "syn") return bad("synonym target '" + f[1] + "' is no token");
      if (kind == "syn")
        v.synonyms_[f[0]] = f[1];
      else
        v.display_[f[0]] = f[1];
    } else if (kind == "trigger") {
      auto eq = std::find(f.begin(), f.end(), "=");
      if (eq == f.begin() || eq == f.end() || eq + 1 == f.end())
        return bad("'trigger' needs 'stems... = tokens...'");
      Trigger t{{f.begin(), eq}, {eq + 1, f.end()}};
      for (const auto& w : t.replacement)
        if (!known(w)) return bad("trigger target '" + w + "' is no token");
      v.triggers_.push_back(std::move(t));
    } else if (kind == "action") {
      if (f.size() < 2) return bad("'action' needs a label and a verb");
      auto slash = std::find(f.begin() + 2, f.end(), "/");
      ActionConcept a{unlabel(f[0]), f[1], {f.begin() + 2, slash}, {}};
      if (slash != f.end()) a.object_words.assign(slash + 1, f.end());
      if (!known(a.verb)) return bad("action verb '" + a.verb + "' is no token");
      for (const auto& m : a.modifiers)
        if (!known(m)) return bad("action modifier '" + m + "' is no token");
      for (const auto& m : a.object_words)
        if (!known(m)) return bad("action object word '" + m + "' is no token");
      v.actions_.push_back(std::move(a));
    } else if (kind == "style") {
      if (f.size() < 2) return bad("'style' needs a label and words");
      StyleConcept s{unlabel(f[0]), {f.begin() + 1, f.end()}};
      for (const auto& w : s.words)
        if (!known(w)) return bad("style word '" + w + "' is no token");
      v.styles_.push_back(std::move(s));
    } else {
      return bad("unknown record '" + kind + "'");
    }
  }
  if (!header) {
    return error(Errc::kParseError, where + ": not a vocabulary file (missing v1 header)");
  }
  if (v.tokens_.empty()) return error(Errc::kParseError, where + ": vocabulary has no tokens");
  return v;
}

Status Vocabulary::save(const std::string& path) const {
  std::ofstream f(path, std::ios::binary);
  if (!f) return error(Errc::kIoError, "cannot write " + path);
  f << serialize();
  f.close();  // the whole file sits in the buffer until close, where a full disk shows
  return f ? Status::ok() : error(Errc::kIoError, "write failed: " + path);
}

Result<Vocabulary> Vocabulary::load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return error(Errc::kNotFound, "cannot open vocabulary " + path);
  std::stringstream ss;
  ss << f.rdbuf();
  return parse(path, ss.str());
}

}  // namespace anim::text
