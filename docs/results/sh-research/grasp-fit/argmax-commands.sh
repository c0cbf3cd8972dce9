#!/usr/bin/env bash
# grasp-fit with the actor's mean residual regressed onto the critic's best
# grid residual (`[algorithm.settings] residual_argmax_coef`), run from
# runs/s41 with grasp-fit/all001/config.toml copied as gf-all001.toml and
# the key added (gf-argmax.toml; gf-argmax-b0.toml sets
# residual_argmax_proximal = 0.0 as well): release builds of 03d68e0 (the
# β = 0 fit: of the working tree just before it, without the proximal term),
# the first two side by side, the third beside a training run.
X=./explorllm
$X grasp-fit gf-all001.toml --scenes 10000 --updates 6000 --every 1000 --out gf-all001 --quiet
$X grasp-fit gf-argmax-b0.toml --scenes 10000 --updates 6000 --every 1000 --out gf-argmax --quiet
$X grasp-fit gf-argmax.toml --scenes 10000 --updates 6000 --every 1000 --out gf-prox1 --quiet
# The RL run's cheaper search (8 rows of 11 x 11 points) at beta = 1 and 0.1,
# each beside the training run (gf-argmax-cheap.toml: gf-argmax.toml with
# residual_argmax_grid = 11 and residual_argmax_rows = 8; -b01 adds
# residual_argmax_proximal = 0.1):
$X grasp-fit gf-argmax-cheap.toml --scenes 10000 --updates 6000 --every 1000 --out gf-cheap --quiet
$X grasp-fit gf-argmax-cheap-b01.toml --scenes 10000 --updates 6000 --every 1000 --out gf-cheap-b01 --quiet
# And at beta = 3 (-b3 adds residual_argmax_proximal = 3.0), beside the training run:
$X grasp-fit gf-argmax-cheap-b3.toml --scenes 10000 --updates 6000 --every 1000 --out gf-cheap-b3 --quiet
# And at beta = 0.3 (-b03 adds residual_argmax_proximal = 0.3), alone:
$X grasp-fit gf-argmax-cheap-b03.toml --scenes 10000 --updates 6000 --every 1000 --out gf-cheap-b03 --quiet
