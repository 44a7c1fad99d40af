"""dynerr analysis: the dynamic-mode error of navigation devices on motion benches.

Pure numpy/scipy (plus pandas and pynmea2 for reading logs); no Django, Celery or plotting.
Implements Gryazin & Belova, Gyroscopy and Navigation 33(2), 2025, pp. 131-141: the error
correlation function (formula 2), its spectral density (formula 1) and the variance as the
area under it, beside the classic deterministic (one sine at a time) method.

The main entry points are re-exported here and imported on first use, so ``import analysis``
stays cheap for the command line.
"""

from importlib import import_module

#: 0.2.0 (issue 18): σ's interval gives back the variance the centring removed (Welch's segments, a
#: drift slower than the record), so the same log gives another interval than 0.1.0 did.
__version__ = "0.2.0"
ANALYSIS_VERSION = __version__

_EXPORTS = {
    "read_log": "readers",
    "preview": "readers",
    "sniff_format": "readers",
    "read_npz": "readers",
    "load_pair": "prepare",
    "align": "prepare",
    "wrap_deg": "prepare",
    "evaluate": "spectral",
    "evaluate_pair": "spectral",
    "frequency_response": "response",
    "predict_sigma": "response",
    "harmonic_run": "deterministic",
    "deterministic_table": "deterministic",
    "SeaStateProfile": "profiles",
    "profile_parametric": "profiles",
    "profile_from_record": "profiles",
    "profile_from_table": "profiles",
    "BenchLimits": "program",
    "synthesize_program": "program",
    "check_motion": "program",
    "simulate_run": "simulate",
    "decide_sequentially": "sequential",
    "SequentialMonitor": "sequential",
    "AnalysisError": "errors",
    "LogFormatError": "errors",
}

__all__ = ["ANALYSIS_VERSION", "__version__", *sorted(_EXPORTS)]


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'analysis' has no attribute {name!r}")
