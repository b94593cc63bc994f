"""The paper's LaTeX labels and citation keys as a reader names them, for what a person reads.

The claims keep the paper's labels (``Theorem 1 (mainthm2)``, ``(arespecial3)``,
``[saberi-lin-stoorvogel, Theorem 2.3]``) in ``results.json``, where a script may match on
them; the reports a person reads print names instead: ``Theorem 1``, ``(the Riccati
equation of Q_rho)``, ``[Saberi, Lin and Stoorvogel, Theorem 2.3]``. The paper's source has
no bibliography (its ``\\cite`` keys only), so a citation is rendered by its authors from the
key, with the venue where the key names one; no year is invented.
"""

import re

__all__ = ["readable", "LABELS", "VENUES"]

#: label -> the name a reader uses. Theorems, lemmas and protocols by their numbers (in the
#: order the paper states them); equations by what they are.
LABELS = {
    "mainthm2": "Theorem 1",
    "mainthm4": "Theorem 2",
    "LbarL": "Lemma 1",
    "prob4": "Problem 1",
    "pscp1": "Protocol 1",
    "pscp3": "Protocol 2",
    "arespecial": "the Riccati equation of P",
    "arespecial3": "the Riccati equation of Q_rho",
    "protoco1": "the protocol form of Problem 1",
    "synch_org": "the synchronization of Problem 1",
    "eqtc": "im E in im B",
    "newsystem2": "the x-bar equation of Theorem 1's proof",
    "newsystem22": "the e equation of Theorem 1's proof",
    "newsystem3": "the cascade of Theorem 2's proof",
    "boundapl": "the Jordan-form similarity of Theorem 1's proof",
    "tweinf": "the L2 bound on e-bar in Theorem 2's proof",
    "homst-agent-model": "the agent model",
    "homst-zeta": "the measurement zeta_i",
    "eqa1": "the localized information zeta-hat_i",
    "info1": "the information Protocol 1 exchanges",
    "rms-s": "the RMS norm",
    "rms-s-s": "the stochastic RMS norm",
    "ass1a": "condition (a)",
    "ass1b": "condition (b)",
    "CaseI": "Figure 2",
    "CaseII": "Figure 3",
    "Architecture": "Figure 1",
}

#: Venue abbreviations that end some citation keys.
VENUES = {"ejc": "European Journal of Control", "auto2017": "Automatica 2017",
          "tac": "IEEE TAC", "ijrnc": "Int. J. Robust Nonlinear Control",
          "automatica": "Automatica", "cdc19": "CDC 2019", "acc2020": "ACC 2020"}

_NUMBERED = re.compile(r"^(Theorem|Lemma|Problem|Protocol|Figure) \d+$")
_PART = re.compile(r"\b(Theorem \d+) (\d)\b")
_CITE = re.compile(r"\[([a-z]+(?:-[a-z0-9]+)+)((?:, [^\]]+)?)\]")


def _author_list(key, short=False):
    parts = key.split("-")
    venue = None
    if parts[-1] in VENUES:
        venue = VENUES[parts.pop()]
    names = [p.capitalize() for p in parts]
    if short and len(names) > 2:
        return f"{names[0]} et al."
    text = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
    return text + (f" ({venue})" if venue and not short else "")


def _label(match):
    label = match.group(2)
    name = LABELS[label]
    before = match.group(1) or ""
    if _NUMBERED.match(name):
        # "Theorem 1 (mainthm2)" -> "Theorem 1"; a bare "(mainthm2)" -> "(Theorem 1)"
        return before.rstrip() if before.strip() == name else f"{before}({name})"
    return f"{before}({name})"


def readable(text, short=False):
    """``text`` with the paper's labels and citation keys replaced by their names.

    With ``short`` (the text drawn in a figure) a citation of more than two authors is
    "First et al." and no venue is named.

    >>> readable("Theorem 1 (mainthm2) 1(d) (eqtc)")
    'Theorem 1, part 1(d) (im E in im B)'
    >>> readable("via [saberi-lin-stoorvogel, Theorem 2.3] and (arespecial3)")
    'via [Saberi, Lin and Stoorvogel, Theorem 2.3] and (the Riccati equation of Q_rho)'
    >>> readable("(arespecial3), Protocol 2")
    'the Riccati equation of Q_rho, Protocol 2'
    """
    if not isinstance(text, str) or not text:
        return text
    labels = "|".join(re.escape(k) for k in sorted(LABELS, key=len, reverse=True))
    numbered = "|".join(re.escape(v) for v in set(LABELS.values()) if _NUMBERED.match(v))
    pattern = re.compile(rf"((?:{numbered}) )?\(({labels})\)")
    # a text that opens with an equation's label (are.Q's "(arespecial3), Protocol 2") names
    # it without the parentheses, which would double those the text is shown in
    opening = re.match(rf"\(({labels})\)", text)
    if opening and not _NUMBERED.match(LABELS[opening.group(1)]):
        text = LABELS[opening.group(1)] + text[opening.end():]
    text = pattern.sub(_label, text)
    # "Theorem 1 (mainthm2) 1(d)" is part 1(d) of Theorem 1, not "Theorem 1 1(d)"
    text = _PART.sub(r"\1, part \2", text)
    return _CITE.sub(lambda m: f"[{_author_list(m.group(1), short)}{m.group(2)}]", text)
