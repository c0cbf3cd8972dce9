#!/usr/bin/env bash
# grasp-fit with each scene's picks drawn narrowly (release build of 23eda88,
# run from runs/s40 with grasp-fit/all001/config.toml copied as gf-all001.toml),
# two at a time beside training runs:
X=./explorllm
$X grasp-fit gf-all001.toml --scenes 10000 --updates 6000 --every 1000 --spread-px 1.5 --centre random --out gf-narrow-random --quiet
$X grasp-fit gf-all001.toml --scenes 10000 --updates 6000 --every 1000 --spread-px 1.5 --centre crop --out gf-narrow-crop --quiet
$X grasp-fit gf-all001.toml --scenes 10000 --updates 6000 --every 1000 --spread-px 3 --centre random --out gf-random-s3 --quiet
$X grasp-fit gf-all001.toml --scenes 10000 --updates 6000 --every 1000 --spread-px 5 --centre crop --out gf-crop-s5 --quiet
# With the local best near the mode (--local-px 3, the default; a later build
# of the same code): the uniform fit again (the same picks and curve as all001)
# and the narrow one.
$X grasp-fit gf-all001.toml --scenes 10000 --updates 6000 --every 1000 --out local/gf-uniform --quiet
$X grasp-fit gf-all001.toml --scenes 10000 --updates 6000 --every 1000 --spread-px 1.5 --centre random --out local/gf-narrow-random --quiet
