# Granular impact workflow -- table of contents.
#   snakemake --cores 2                          demo scene, end to end
#   snakemake --cores 2 --config scenes=paper    the paper's 100 Rm x 50 Rm scene
# Scenes: workflows/scenes/*.yaml; which to run and sweeps: workflows/config/default.yaml.
# Data flow: scene -> deposit.lig -> impact.lig -> postproc analyse -> tables -> figures;
#            impact dumps -> postproc vtk / render -> ParaView time series and pictures.


# paths of the workflow's own files are relative to this file (workflow.basedir), so the
# workflow runs from any folder (snakemake -s PATH/Snakefile -d WORKDIR) and as a module;
# results/ is written in the working directory
import os


configfile: os.path.join(workflow.current_basedir, "workflows", "config", "default.yaml")


report: "workflows/report/workflow.rst"


include: "workflows/rules/common.smk"
include: "workflows/rules/simulate.smk"
include: "workflows/rules/analyse.smk"
include: "workflows/rules/ensemble.smk"
include: "workflows/rules/restitution.smk"
include: "workflows/rules/accuracy.smk"
include: "workflows/rules/vtk.smk"


# cheap steps (seconds, little memory) run in the Snakemake process itself under a cluster
# executor (workflows/profiles/slurm) instead of waiting in the queue for a job of their own
localrules:
    all,
    figures,
    sweep_table,
    restitution,
    ensemble,
    reproduction,
    ensemble_reproduction,
    accuracy_manifest,
    accuracy_report,
    accuracy,


rule all:
    default_target: True
    input:
        final_targets(),
