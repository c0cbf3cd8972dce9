//! Soft Actor-Critic on candle with the paper's object-centric attention network and hand-written CPU kernels.
