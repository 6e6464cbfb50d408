# Mesh-convergence study (docs/finite_rate.md): `snakemake --cores 2 convergence`.  Its own study
# file, independent of the study selected above; outputs under results/convergence/.
CONVERGENCE = str(DEFAULT_CONVERGENCE)


rule convergence:
    input:
        # its stage file, written when the DAG needs it: the study file's text, headed by the hash of the
        # resolved study and of the code of `hotspots convergence` (an edit under solver/ reruns it)
        lambda w: convergence_stage(CONVERGENCE),
    output:
        nc="results/convergence/products/convergence.nc",
        fig=report("results/convergence/figures/convergence.png", category="Convergence"),
        pathwise=report("results/convergence/figures/pathwise.png", category="Convergence"),
        shell=report("results/convergence/figures/shell.png", category="Convergence"),
    log:
        "results/convergence/logs/convergence.log",
    benchmark:
        "results/convergence/benchmarks/convergence.tsv"
    threads: 2
    resources:
        mem_mb=lambda w, threads: convergence_resources(CONVERGENCE, threads)[0],
        runtime=lambda w, threads: convergence_resources(CONVERGENCE, threads)[1],
    conda:
        ENV
    shell:
        "hotspots convergence {input} -o {output.nc} --figure {output.fig} --pathwise-figure {output.pathwise} "
        "--shell-figure {output.shell} --jobs {threads} 2> {log}"
