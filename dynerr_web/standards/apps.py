from django.apps import AppConfig


class StandardsConfig(AppConfig):
    """Reference standards. Above certificates, benchruns and benches, it plugs into them here
    (registries and hooks they declare) instead of being imported by them; these are the
    app's only function-level imports."""

    name = "dynerr_web.standards"
    label = "standards"
    verbose_name = "reference standards"

    def ready(self) -> None:
        from dynerr_web.benches.hooks import reference_calibration_hook
        from dynerr_web.benchruns.hooks import bench_in_calibration_hook, run_created_hook
        from dynerr_web.certificates.conditions import Check, register_check

        from .selectors import bench_reference_calibration, reference_standard_check
        from .services import references_in_calibration, run_references_freeze

        # A bench's budget takes the reference's uncertainty from its valid certificate.
        reference_calibration_hook.connect(bench_reference_calibration)
        # A run's bench is in calibration only with its standards; a run freezes them.
        bench_in_calibration_hook.connect(references_in_calibration)
        run_created_hook.connect(run_references_freeze)
        # The standards frozen with the run, checked right after the bench's calibration.
        register_check(Check("reference_standard", reference_standard_check), after="calibration")
