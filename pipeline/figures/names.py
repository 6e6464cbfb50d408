"""The figure files a study and a sweep write, in drawing order: one definition for the Snakefile (through
pipeline.workflow), pipeline.figures.paper and pipeline.studies.sweep.  No imports, so that the workflow can read them
without loading matplotlib."""

FIGURES = ("fig3_profiles.png", "fig4_means_vs_sigma.png", "fig5_mean_fields.png", "fig6_probe.png",
           "fig7_residence.png", "convergence_probe.png")
SWEEP_FIGURES = ("sweep_fig4_means.png", "sweep_fig6_probe.png")
#: the figures of the pore-shell model (hotspot.model: shell) and of the material-frame accumulators
#: (analysis.material_frame), drawn after FIGURES; and the sweep's figure of P_runaway against the swept key
RUNAWAY_FIGURES = ("fig8_runaway.png",)
MATERIAL_FIGURES = ("fig9_material_residence.png",)
SWEEP_RUNAWAY_FIGURES = ("sweep_runaway.png",)


def study_figures(cfg) -> tuple:
    """The figure files of a study point: FIGURES, then those of its optional products (its config says which)."""
    return (FIGURES + (RUNAWAY_FIGURES if cfg.hotspot.model == "shell" else ())
            + (MATERIAL_FIGURES if cfg.analysis.material_frame else ()))


def sweep_figures_of(cfg) -> tuple:
    """The figure files of a sweep: SWEEP_FIGURES, then P_runaway against the swept key with the shell model."""
    return SWEEP_FIGURES + (SWEEP_RUNAWAY_FIGURES if cfg.hotspot.model == "shell" else ())
