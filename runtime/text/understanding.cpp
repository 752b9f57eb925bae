#include "runtime/text/understanding.hpp"

#include <algorithm>
#include <map>
#include <tuple>

#include "runtime/text/stem.hpp"

namespace anim::text {

namespace {

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string out;
  for (size_t i = 0; i < v.size(); ++i) {
    if (i) out += sep;
    out += v[i];
  }
  return out;
}

struct Tokens {
  std::vector<std::string> tokens, known, unknown;
  std::vector<int64_t> ids;
};

Tokens tokenize(const Vocabulary& vocab, const std::vector<std::string>& words,
                const std::vector<std::string>& stems, bool with_abbreviations) {
  Tokens out;
  for (size_t i = 0; i < words.size();) {
    const Trigger* hit = nullptr;
    for (const auto& t : vocab.triggers()) {  // longest first
      if (!with_abbreviations && t.abbreviation()) continue;
      if (i + t.stems.size() <= stems.size() &&
          std::equal(t.stems.begin(), t.stems.end(), stems.begin() + static_cast<long>(i))) {
        hit = &t;
        break;
      }
    }
    if (hit != nullptr) {
      for (size_t k = 0; k < hit->stems.size(); ++k) out.known.push_back(words[i + k]);
      for (const auto& r : hit->replacement) {
        out.tokens.push_back(r);
        out.ids.push_back(vocab.id_of_token(r));
      }
      i += hit->stems.size();
      continue;
    }
    const std::string c = vocab.canonical(words[i]);
    if (c.empty()) {
      out.unknown.push_back(words[i]);
    } else {
      out.known.push_back(words[i]);
      out.tokens.push_back(c);
      out.ids.push_back(vocab.id_of_token(c));
    }
    ++i;
  }
  return out;
}

// Matches of `want` in the multiset `have` ("bye bye" needs two "bye").
int multiset_matches(const std::vector<std::string>& want, std::map<std::string, int> have) {
  int n = 0;
  for (const auto& w : want) {
    auto it = have.find(w);
    if (it != have.end() && it->second > 0) {
      --it->second;
      ++n;
    }
  }
  return n;
}

struct Detection {
  const ActionConcept* action = nullptr;
  bool ambiguous = false;
};

// Best action: its verb present; then most name words matched, fewest unmatched, most object
// words matched ("turn left while walking" -> turn left, not walk left). A tie is ambiguous.
Detection detect_action(const Vocabulary& vocab, const std::vector<std::string>& tokens) {
  std::map<std::string, int> have;
  for (const auto& t : tokens) ++have[t];
  Detection d;
  std::tuple<int, int, int> best{-1, 0, 0};
  for (const auto& a : vocab.actions()) {
    if (!have.count(a.verb)) continue;
    const int m = multiset_matches(a.modifiers, have);
    const int o = multiset_matches(a.object_words, have);
    const std::tuple<int, int, int> score{m, -(static_cast<int>(a.modifiers.size()) - m), o};
    if (d.action == nullptr || score > best) {
      best = score;
      d.action = &a;
      d.ambiguous = false;
    } else if (score == best) {
      d.ambiguous = true;
    }
  }
  return d;
}

}  // namespace

std::string Understanding::summary() const {
  std::string s;
  if (accepted) {
    s = "understood action '" + action + "'";
    if (!action_label.empty()) s += " (" + action_label + ")";
    if (!style.empty()) s += ", style '" + style + "'";
  } else {
    s = "rejected: " + error;
  }
  if (!unknown_words.empty()) s += "; unknown words ignored: " + join(unknown_words, ", ");
  return s;
}

Understanding understand(const Vocabulary& vocab, const std::string& text) {
  Understanding u;
  u.text = text;
  const auto words = split_words(text);
  std::vector<std::string> stems;
  for (const auto& w : words) stems.push_back(stem(w));

  Tokens tk = tokenize(vocab, words, stems, false);
  Detection det = detect_action(vocab, tk.tokens);
  if (det.action == nullptr || det.ambiguous) {
    // Abbreviations ("wave" = wave right hand, "bye" = say bye) settle what is otherwise open.
    Tokens t2 = tokenize(vocab, words, stems, true);
    Detection d2 = detect_action(vocab, t2.tokens);
    if (d2.action != nullptr && t2.tokens != tk.tokens) {
      tk = std::move(t2);
      det = d2;
    }
  }
  u.tokens = std::move(tk.tokens);
  u.token_ids = std::move(tk.ids);
  u.known_words = std::move(tk.known);
  u.unknown_words = std::move(tk.unknown);

  std::map<std::string, int> have;
  for (const auto& t : u.tokens) ++have[t];
  size_t best_style = 0;
  for (const auto& s : vocab.styles()) {
    if (s.words.empty()) continue;
    if (multiset_matches(s.words, have) == static_cast<int>(s.words.size()) &&
        s.words.size() > best_style) {
      best_style = s.words.size();
      u.style = s.label;
    }
  }
  if (det.action != nullptr) {
    u.action_label = det.action->label;
    u.action = det.action->verb;
    // Report the verb in its plain form ("wave", not the stem "wav").
    for (const auto& w : vocab.action_words()) {
      if (vocab.canonical(w) == u.action) u.action = w;
    }
    u.accepted = true;
  } else {
    u.known_actions = vocab.action_words();
    u.error =
        "no known action word in \"" + text + "\"; known actions: " + join(u.known_actions, ", ");
  }
  return u;
}

}  // namespace anim::text
