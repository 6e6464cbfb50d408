# hotspots workflow: [sweep points x] sigma sweep x realization chunks -> per-sigma products -> summary -> figures.
# Wiring only; every rule calls a `hotspots` verb.  Default study: configs/paper.yaml.
#   snakemake --cores 2                                   # the paper study
#   snakemake --cores 2 --configfile configs/quick.yaml   # another study
#   snakemake --cores 2 --config 'set=["grid.cells=400"]' # dotted overrides, like `hotspots -s`
#   snakemake --workflow-profile profiles/slurm           # on a SLURM cluster (README)
#   snakemake --cores 2 sensitivity                       # Sobol' indices (configs/sensitivity.yaml)
#   snakemake rare --cores 2 --configfile configs/quick.yaml  # a target with a study file: the target first
#   (--configfile and --config take every word after them, so a target after them is read as a file)
# Each rule reads its stage file <dir>/stages/<stage>.yaml, rewritten only when the config part or the code
# the stage uses changes (pipeline/workflow.py), so reruns follow what changed.
import os
import re
import sys

from pipeline.workflow import (DEFAULT_CONVERGENCE, DEFAULT_SENSITIVITY, DEFAULT_STUDY, FIGURES, SWEEP_FIGURES,
                               convergence_stage, plan, sensitivity_plan, sensitivity_requested)

# `snakemake --cores 2 sensitivity` without a study file runs configs/sensitivity.yaml (pipeline/workflow.py)
SENS_REQUESTED = sensitivity_requested(sys.argv)
P = plan(config, local=workflow.local_exec, default=DEFAULT_SENSITIVITY if SENS_REQUESTED else DEFAULT_STUDY)
OUT = P.out
ENV = "pipeline/envs/hotspots.yaml"


wildcard_constraints:
    pdir="|".join(re.escape(d) for d in P.point_dirs),
    s=r"\d+",
    c=r"\d+",


report: "pipeline/report/workflow.rst"


rule all:
    input:
        P.targets(),


rule warmup:
    input:
        "{pdir}/stages/chunk.yaml",
    output:
        "{pdir}/.numba_warm",
    log:
        "{pdir}/logs/warmup.log",
    threads: 2
    resources:
        mem_mb=lambda w: P.chunk_mem_mb(w.pdir),
        runtime=15,
    conda:
        ENV
    shell:
        "hotspots warmup {input} --jobs {threads} -o {output} 2> {log}"


rule chunk:
    input:
        config="{pdir}/stages/chunk.yaml",
        warm="{pdir}/.numba_warm",
    output:
        "{pdir}/sigma_{s}/chunk_{c}.nc",
    log:
        "{pdir}/logs/chunk_s{s}_c{c}.log",
    benchmark:
        "{pdir}/benchmarks/chunk_s{s}_c{c}.tsv"
    threads: 1
    resources:
        mem_mb=lambda w: P.chunk_mem_mb(w.pdir),
        runtime=lambda w: P.chunk_runtime_min(w.pdir),
    conda:
        ENV
    shell:
        "NUMBA_NUM_THREADS=1 hotspots run-chunk {input.config} --sigma-index {wildcards.s} --chunk {wildcards.c} "
        "-o {output} 2> {log}"


rule reduce:
    input:
        config="{pdir}/stages/reduce.yaml",
        chunks=lambda w: P.chunk_files(w.pdir, w.s),
    output:
        "{pdir}/products/sigma_{s}.nc",
    log:
        "{pdir}/logs/reduce_s{s}.log",
    benchmark:
        "{pdir}/benchmarks/reduce_s{s}.tsv"
    resources:
        mem_mb=2000,
        runtime=30,
    conda:
        ENV
    shell:
        "hotspots reduce {input.config} --sigma-index {wildcards.s} -o {output} {input.chunks} 2> {log}"


rule summarize:
    input:
        config="{pdir}/stages/summarize.yaml",
        products=lambda w: P.product_files(w.pdir),
    output:
        "{pdir}/products/summary.nc",
    log:
        "{pdir}/logs/summarize.log",
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        ENV
    shell:
        "hotspots summarize {input.config} -o {output} {input.products} 2> {log}"


rule figures:
    input:
        config="{pdir}/stages/figures.yaml",
        summary="{pdir}/products/summary.nc",
        products=lambda w: P.product_files(w.pdir),
    output:
        [report(f"{{pdir}}/figures/{name}", category="Figures", caption="pipeline/report/figure.rst") for name in FIGURES],
    log:
        "{pdir}/logs/figures.log",
    params:
        out_dir=lambda w, output: os.path.dirname(output[0]),
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        ENV
    shell:
        "hotspots figures {input.config} --out-dir {params.out_dir} --summary {input.summary} {input.products} 2> {log}"


if P.sweep is not None:

    rule summarize_sweep:
        input:
            config=f"{OUT}/stages/summarize.yaml",
            summaries=P.point_summaries(),
        output:
            f"{OUT}/products/summary.nc",
        log:
            f"{OUT}/logs/summarize_sweep.log",
        resources:
            mem_mb=1000,
            runtime=10,
        conda:
            ENV
        shell:
            "hotspots summarize {input.config} -o {output} {input.summaries} 2> {log}"

    rule figures_sweep:
        input:
            config=f"{OUT}/stages/figures.yaml",
            summary=f"{OUT}/products/summary.nc",
            points=P.point_summaries(),
        output:
            [report(f"{OUT}/figures/{name}", category="Sweep", caption="pipeline/report/figure.rst") for name in SWEEP_FIGURES],
        log:
            f"{OUT}/logs/figures_sweep.log",
        params:
            out_dir=f"{OUT}/figures",
        resources:
            mem_mb=1000,
            runtime=10,
        conda:
            ENV
        shell:
            "hotspots figures {input.config} --out-dir {params.out_dir} --summary {input.summary} {input.points} 2> {log}"


# ---- rare events (issue 13): subset simulation, `snakemake --cores 2 rare` -------------------------------
# A level's Markov chains start from the previous level's samples, so the levels of one sigma run in
# sequence: one job per (sigma, level), each reading the previous level's file; the sigma values run in
# parallel. The grid is static (max_levels jobs per sigma); a level after the stopping rule fired copies
# its predecessor without solver runs. See pipeline/rare/study.py.
# Rare-event studies run on a study without a sweep (its one point is results/<study>).
RARE = P.points[0] if P.sweep is None else None
RARE_LEVELS = RARE.cfg.rare_event.max_levels if RARE is not None and RARE.cfg.rare_event is not None else 0
RARE_MC = ([f for f in (f"{OUT}/sigma_{s}/chunk_{c}.nc" for s in RARE.sigmas for c in RARE.chunks) if os.path.exists(f)]
           if RARE is not None else [])


rule rare:
    input:
        f"{OUT}/products/rare_events.nc",
        f"{OUT}/figures/rare_events.png",


rule rare_level:
    input:
        config=f"{OUT}/stages/rare.yaml",
        warm=f"{OUT}/.numba_warm",
        previous=lambda w: [] if int(w.l) == 0 else [f"{OUT}/rare/sigma_{w.s}/level_{int(w.l) - 1}.nc"],
    output:
        f"{OUT}/rare/sigma_{{s}}/level_{{l}}.nc",
    wildcard_constraints:
        s=r"\d+",
        l=r"\d+",
    params:
        previous=lambda w, input: f"--previous {input.previous[0]}" if input.previous else "",
    log:
        f"{OUT}/logs/rare_s{{s}}_l{{l}}.log",
    benchmark:
        f"{OUT}/benchmarks/rare_s{{s}}_l{{l}}.tsv"
    threads: 2  # a level is a sequence of batches; threads split each batch's lanes (bits unchanged)
    conda:
        ENV
    shell:
        "NUMBA_NUM_THREADS={threads} hotspots rare-level {input.config} --sigma-index {wildcards.s} "
        "--level {wildcards.l} --threads {threads} {params.previous} -o {output} 2> {log}"


rule rare_product:
    input:
        config=f"{OUT}/stages/rare.yaml",
        levels=expand(f"{OUT}/rare/sigma_{{s}}/level_{RARE_LEVELS - 1}.nc", s=RARE.sigmas if RARE is not None else []),
    output:
        f"{OUT}/products/rare_events.nc",
    log:
        f"{OUT}/logs/rare_product.log",
    conda:
        ENV
    shell:
        "hotspots rare-product {input.config} -o {output} {input.levels} 2> {log}"


rule rare_figure:
    input:
        config=f"{OUT}/stages/rare.yaml",
        product=f"{OUT}/products/rare_events.nc",
    output:
        f"{OUT}/figures/rare_events.png",
    params:
        mc=" ".join(RARE_MC),  # plain Monte Carlo chunk files, where they exist (not required)
    log:
        f"{OUT}/logs/rare_figure.log",
    conda:
        ENV
    shell:
        "hotspots rare-figure {input.config} --product {input.product} -o {output} --mc {params.mc} 2> {log}"


# Mesh-convergence study (docs/finite_rate.md): `snakemake --cores 2 convergence`.  Its own study
# file, independent of the study selected above; outputs under results/convergence/.
CONVERGENCE = str(DEFAULT_CONVERGENCE)


rule convergence:
    input:
        # its stage file, written when the DAG needs it: the study file's text, headed by the hash of the
        # resolved study and of the code of `hotspots convergence` (an edit under solver/ reruns it)
        lambda w: convergence_stage(CONVERGENCE, "results/convergence/stages/convergence.yaml"),
    output:
        nc="results/convergence/products/convergence.nc",
        fig=report("results/convergence/figures/convergence.png", category="Convergence"),
        pathwise=report("results/convergence/figures/pathwise.png", category="Convergence"),
    log:
        "results/convergence/logs/convergence.log",
    benchmark:
        "results/convergence/benchmarks/convergence.tsv"
    threads: 2
    conda:
        ENV
    shell:
        "hotspots convergence {input} -o {output.nc} --figure {output.fig} --pathwise-figure {output.pathwise} "
        "--jobs {threads} 2> {log}"


# Global sensitivity analysis (docs/sensitivity.md): `snakemake --cores 2 sensitivity`.  The sensitivity block of
# the selected study (configs/sensitivity.yaml when no study file is given, see above); chunk jobs of whole base
# samples, then the indices and their bar chart.  See pipeline/sensitivity/analysis.py.
SENS = sensitivity_plan(P, requested=SENS_REQUESTED)
SOUT = SENS.dir


rule sensitivity:
    input:
        SENS.product,
        SENS.figure,


rule sensitivity_warmup:
    input:
        f"{SOUT}/stages/sensitivity.yaml",
    output:
        f"{SOUT}/.numba_warm_sensitivity",
    log:
        f"{SOUT}/logs/sensitivity_warmup.log",
# Multilevel Monte Carlo over grids (pipeline/mlmc/estimators.py, mlmc_runs.py): `snakemake --cores 2 mlmc`.  The selected
# study if it has an `mlmc` block, else configs/mlmc.yaml; outputs under results/<that study>/.  Per sigma, a
# static chain of mlmc.max_rounds checkpoints: round k reads the samples round k-1 asked for and asks for the
# next ones (the passes of Giles' adaptive algorithm); a round after the algorithm finished repeats its
# predecessor.  The samples are level files of at most mlmc.chunk_size coupled pairs, one job each.
from pipeline.workflow import MlmcPlan

M = MlmcPlan(P)
MO = M.out


def _round_files(s, k):
    """The level files the plan of round k of sigma index s asks for (waits for that checkpoint)."""
    return M.plan_files(checkpoints.mlmc_round.get(s=s, k=k).output[0])


rule mlmc:
    input:
        f"{MO}/products/mlmc.nc",
        f"{MO}/figures/mlmc.png",


rule mlmc_warmup:
    input:
        f"{MO}/stages/mlmc.yaml",
    output:
        f"{MO}/.numba_warm_mlmc",
    log:
        f"{MO}/logs/mlmc_warmup.log",
    threads: 2
    conda:
        ENV
    shell:
        "hotspots warmup {input} --jobs {threads} -o {output} 2> {log}"


rule sensitivity_chunk:
    input:
        config=f"{SOUT}/stages/sensitivity.yaml",
        warm=SENS.warm(),
    output:
        f"{SOUT}/sensitivity/chunk_{{k}}.nc",
    wildcard_constraints:
        k=r"\d+",
    log:
        f"{SOUT}/logs/sensitivity_chunk_{{k}}.log",
    benchmark:
        f"{SOUT}/benchmarks/sensitivity_chunk_{{k}}.tsv"
    threads: 1
    conda:
        ENV
    shell:
        "NUMBA_NUM_THREADS=1 hotspots sensitivity-chunk {input.config} --chunk {wildcards.k} -o {output} 2> {log}"


rule sensitivity_product:
    input:
        config=f"{SOUT}/stages/sensitivity.yaml",
        chunks=SENS.chunk_files(),
    output:
        nc=SENS.product,
        fig=report(SENS.figure, category="Sensitivity"),
    log:
        f"{SOUT}/logs/sensitivity_product.log",
    conda:
        ENV
    shell:
        "hotspots sensitivity-product {input.config} -o {output.nc} --figure {output.fig} {input.chunks} 2> {log}"
rule mlmc_level:
    input:
        config=f"{MO}/stages/mlmc.yaml",
        warm=f"{MO}/.numba_warm_mlmc",
    output:
        f"{MO}/mlmc/sigma_{{s}}/level_{{l}}/samples_{{a}}_{{b}}.nc",
    wildcard_constraints:
        s=r"\d+",
        l=r"\d+",
        a=r"\d+",
        b=r"\d+",
    params:
        n=lambda w: int(w.b) - int(w.a),
    log:
        f"{MO}/logs/mlmc_s{{s}}_l{{l}}_{{a}}_{{b}}.log",
    benchmark:
        f"{MO}/benchmarks/mlmc_s{{s}}_l{{l}}_{{a}}_{{b}}.tsv"
    threads: 1
    resources:
        mem_mb=1500,
        runtime=lambda w: M.level_runtime_min(int(w.l), int(w.b) - int(w.a)),
    conda:
        ENV
    shell:
        "NUMBA_NUM_THREADS=1 hotspots mlmc-level {input.config} --sigma-index {wildcards.s} --level {wildcards.l} "
        "--start {wildcards.a} --count {params.n} -o {output} 2> {log}"


checkpoint mlmc_round:
    input:
        config=f"{MO}/stages/mlmc.yaml",
        previous=lambda w: [] if int(w.k) == 0 else [f"{MO}/mlmc/sigma_{w.s}/round_{int(w.k) - 1}.yaml"],
        levels=lambda w: [] if int(w.k) == 0 else _round_files(w.s, int(w.k) - 1),
    output:
        f"{MO}/mlmc/sigma_{{s}}/round_{{k}}.yaml",
    wildcard_constraints:
        s=r"\d+",
        k=r"\d+",
    params:
        previous=lambda w, input: f"--previous {input.previous[0]}" if input.previous else "",
        levels=lambda w, input: f"--levels {' '.join(input.levels)}" if input.levels else "",
    log:
        f"{MO}/logs/mlmc_round_s{{s}}_k{{k}}.log",
    conda:
        ENV
    shell:
        "hotspots mlmc-plan {input.config} --sigma-index {wildcards.s} --round {wildcards.k} {params.previous} "
        "-o {output} {params.levels} 2> {log}"


rule mlmc_product:
    input:
        config=f"{MO}/stages/mlmc.yaml",
        levels=lambda w: [f for s in M.sigmas for f in _round_files(s, M.rounds - 1)],
    output:
        nc=f"{MO}/products/mlmc.nc",
        fig=report(f"{MO}/figures/mlmc.png", category="Multilevel Monte Carlo"),
    log:
        f"{MO}/logs/mlmc_product.log",
    conda:
        ENV
    shell:
        "hotspots mlmc {input.config} -o {output.nc} --figure {output.fig} {input.levels} 2> {log}"
