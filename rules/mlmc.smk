# Multilevel Monte Carlo over grids (pipeline/mlmc/estimators.py, runs.py): `snakemake --cores 2 mlmc`.  The selected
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
        M.stage("mlmc"),
    output:
        f"{MO}/.numba_warm_mlmc",
    log:
        f"{MO}/logs/mlmc_warmup.log",
    threads: 2
    resources:
        mem_mb=1000,
        runtime=15  # a cold compile of the kernels, as the study's warm-up,
    conda:
        ENV
    shell:
        "hotspots warmup {input} --jobs {threads} -o {output} 2> {log}"



rule mlmc_level:
    input:
        config=M.stage("mlmc"),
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
        config=M.stage("mlmc"),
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
    resources:
        runtime=M.small_job_minutes(),
    conda:
        ENV
    shell:
        "hotspots mlmc-plan {input.config} --sigma-index {wildcards.s} --round {wildcards.k} {params.previous} "
        "-o {output} {params.levels} 2> {log}"


rule mlmc_product:
    input:
        config=M.stage("mlmc"),
        levels=lambda w: [f for s in M.sigmas for f in _round_files(s, M.rounds - 1)],
    output:
        nc=f"{MO}/products/mlmc.nc",
        fig=report(f"{MO}/figures/mlmc.png", category="Multilevel Monte Carlo"),
    log:
        f"{MO}/logs/mlmc_product.log",
    resources:
        runtime=M.small_job_minutes(),
    conda:
        ENV
    shell:
        "hotspots mlmc {input.config} -o {output.nc} --figure {output.fig} {input.levels} 2> {log}"
