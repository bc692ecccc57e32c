"""Test-session hooks shared by the whole suite."""

from . import _stats


def pytest_terminal_summary(terminalreporter):
    if len(_stats.FUZZ) > 1:
        counts = ", ".join(f"{k}: {v}" for k, v in sorted(_stats.FUZZ.items()) if k != "seed")
        terminalreporter.write_line(
            f"rpam fuzz: seed {_stats.FUZZ['seed']} (replay with RPAM_FUZZ_SEED={_stats.FUZZ['seed']}); "
            f"{counts}"
        )
