# hotspots workflow: [sweep points x] sigma sweep x realization chunks -> per-sigma products -> summary -> figures.
# Wiring only; every rule calls a `hotspots` verb.  Default study: configs/paper.yaml.
#   snakemake --cores 2                                        # the paper study
#   snakemake --cores 2 --configfile configs/quick.yaml        # another study
#   snakemake rare --cores 2 --configfile configs/quick.yaml   # a target with a study file: the target first
#   (--configfile and --config take every word after them, so a target after them is read as a file)
#   snakemake --cores 2 --config 'set=["grid.cells=400"]'      # dotted overrides, like `hotspots -s`
#   snakemake --workflow-profile profiles/slurm                # on a SLURM cluster (README)
#   snakemake sensitivity --cores 2                            # Sobol' indices (configs/sensitivity.yaml)
# The rules are in rules/*.smk: study (chunks, products, summary, figures, sweeps), rare, convergence,
# sensitivity, mlmc.
# Each rule reads its stage file <dir>/stages/<stage>-<digest>.yaml, named by the hash of the config part and
# the code the stage uses (pipeline/workflow.py, pipeline/codehash.py), so reruns follow what changed.
import os
import re
import sys

from pipeline.workflow import (DEFAULT_CONVERGENCE, DEFAULT_SENSITIVITY, DEFAULT_STUDY, FIGURES, SWEEP_FIGURES,
                               convergence_resources, convergence_stage, plan, sensitivity_plan,
                               sensitivity_requested)

# `snakemake --cores 2 sensitivity` without a study file runs configs/sensitivity.yaml (pipeline/workflow.py)
SENS_REQUESTED = sensitivity_requested(sys.argv)
P = plan(config, local=workflow.local_exec, default=DEFAULT_SENSITIVITY if SENS_REQUESTED else DEFAULT_STUDY)
OUT = P.out
# absolute paths: a relative one in rules/*.smk would be read relative to rules/
ENV = os.path.join(workflow.basedir, "pipeline", "envs", "hotspots.yaml")
CAPTION = os.path.join(workflow.basedir, "pipeline", "report", "figure.rst")


wildcard_constraints:
    pdir="|".join(re.escape(d) for d in P.point_dirs),
    s=r"\d+",
    c=r"\d+",


report: "pipeline/report/workflow.rst"


rule all:
    input:
        P.targets(),


# Stage files: <dir>/stages/<stage>-<digest>.yaml, the digest of (the config part, the code) the stage uses in
# the name (pipeline/workflow.py); a new digest is a new file, which the rules reading it then rerun for.
# Written here, not when the Snakefile is parsed (dry runs and cluster jobs parse it too).
rule stage_file:
    output:
        "{sdir}/stages/{stage}-{digest}.yaml",
    wildcard_constraints:
        sdir=r".+",
        stage=r"[a-z_]+",
        digest=r"[0-9a-f]+",
    log:
        "{sdir}/logs/stage_{stage}-{digest}.log",
    localrule: True
    shell:
        "hotspots stage-file -o {output} 2> {log}"


include: "rules/study.smk"
include: "rules/rare.smk"
include: "rules/convergence.smk"
include: "rules/sensitivity.smk"
include: "rules/mlmc.smk"
