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
        SENS.stage("sensitivity"),
    output:
        f"{SOUT}/.numba_warm_sensitivity",
    log:
        f"{SOUT}/logs/sensitivity_warmup.log",
    threads: 2
    resources:
        mem_mb=1000,
        runtime=15  # a cold compile of the kernels, as the study's warm-up,
    conda:
        ENV
    shell:
        "hotspots warmup {input} --jobs {threads} -o {output} 2> {log}"


rule sensitivity_chunk:
    input:
        config=SENS.stage("sensitivity"),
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
    resources:
        mem_mb=1000,
        runtime=lambda w: SENS.chunk_runtime_min(),
    conda:
        ENV
    shell:
        "NUMBA_NUM_THREADS=1 hotspots sensitivity-chunk {input.config} --chunk {wildcards.k} -o {output} 2> {log}"


rule sensitivity_product:
    input:
        config=SENS.stage("sensitivity"),
        chunks=SENS.chunk_files(),
    output:
        nc=SENS.product,
        fig=report(SENS.figure, category="Sensitivity"),
    log:
        f"{SOUT}/logs/sensitivity_product.log",
    resources:
        mem_mb=1000,
        runtime=lambda w: SENS.small_job_minutes(),
    conda:
        ENV
    shell:
        "hotspots sensitivity-product {input.config} -o {output.nc} --figure {output.fig} {input.chunks} 2> {log}"
