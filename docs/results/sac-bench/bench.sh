#!/usr/bin/env bash
# The SAC update of the paper network against Stable-Baselines3's, in one
# shell, alternating, three runs each (batch 256, 60 updates, 2 threads).
# EXPLORLLM: a release build of the CLI. SB3_PY: a Python with
# stable-baselines3 2.9.2 installed (python3 -m venv V && V/bin/pip install
# stable-baselines3==2.9.2). PEER: sb3_sac_updates.py, the SB3 peer script of
# the project's shared notes (the research code's AttentionFeatureExtractor
# re-typed, timed the same way).
set -eu
cd "$(dirname "$0")"
: "${EXPLORLLM:?set EXPLORLLM to a release explorllm binary}"
: "${SB3_PY:?set SB3_PY to a python with stable-baselines3}"
: "${PEER:?set PEER to sb3_sac_updates.py}"
rm -f explorllm.jsonl sb3.txt
for i in 1 2 3; do
  "$EXPLORLLM" bench sac --batch 256 --updates 60 --threads 2 --json 2>/dev/null | tail -1 >> explorllm.jsonl
  "$SB3_PY" "$PEER" 60 2 2>&1 | tail -1 >> sb3.txt
done
