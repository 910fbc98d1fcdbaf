"""What a tuned design's file records of how it was made: the seeds of the draws its design saw
and the seed of its certificate (the lines starting "#:" that tune writes at the top).

A certificate is the scenario approach's claim only on draws that are independent of the design
(docs/gain_conditions.md). tune's design flies the draws of its design seed and, from the second
round on, the failures of its earlier rounds' certificates; each round certifies on a seed of its
own that no design step used. verify-gains reads the record and refuses to certify a file on
the draws its design saw.
"""

from pathlib import Path

from aerialmanip_cg.scenario import Scenario, ScenarioError

MARK = "#:"
_DESIGN = "design seeds:"


def record_lines(design_seeds: list[int], certificate_seed: int, beta: float, rounds: int) -> list[str]:
    """The header lines of the seeds: those the design saw, and the certificate's with the share
    of 1 - beta it was held to (beta / rounds: the union bound over the rounds tune may try)."""
    return [
        f"{MARK} {_DESIGN} {', '.join(str(s) for s in design_seeds)}",
        f"{MARK} certificate seed: {certificate_seed}, at confidence 1 - {beta / rounds:.3g} (1 - {beta:g} "
        f"split over the {rounds} rounds allowed, so the claim holds at 1 - {beta:g} whichever round passed)",
    ]


def design_seeds(text: str) -> set[int]:
    """The design seeds a scenario file's header records (none without one)."""
    for line in text.splitlines():
        if not line.startswith(MARK):
            break
        body = line[len(MARK) :].strip()
        if body.startswith(_DESIGN):
            return {int(s) for s in body[len(_DESIGN) :].replace(",", " ").split() if s.isdigit()}
    return set()


def seen_seeds(scenario: Scenario) -> set[int]:
    """The design seeds the scenario's file records (none for a scenario without a file)."""
    if not scenario.source or not Path(scenario.source).is_file():
        return set()
    return design_seeds(Path(scenario.source).read_text())


def check_independent(scenario: Scenario, seed: int, seen: set[int] | None = None) -> None:
    """ScenarioError when the scenario's file (or seen, its seen_seeds) records that its design
    saw the draws of `seed`."""
    if seed in (seen_seeds(scenario) if seen is None else seen):
        raise ScenarioError(
            f"{scenario.source}: its design saw the draws of seed {seed} (its '{MARK} {_DESIGN}' line), so a "
            "certificate on them would not be independent of the design: certify with another --seed"
        )
