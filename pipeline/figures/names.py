"""The figure files a study and a sweep write, in drawing order: one definition for the Snakefile (through
pipeline.workflow), pipeline.figures.paper and pipeline.studies.sweep.  No imports, so that the workflow can read them
without loading matplotlib."""

FIGURES = ("fig3_profiles.png", "fig4_means_vs_sigma.png", "fig5_mean_fields.png", "fig6_probe.png",
           "fig7_residence.png", "convergence_probe.png")
SWEEP_FIGURES = ("sweep_fig4_means.png", "sweep_fig6_probe.png")
