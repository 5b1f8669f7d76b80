//! The actor and critic MLPs as fused CPU code: one implementation for training (forward, backward,
//! global-norm clipping, Adam) and for inference (rollout batches and batch-1 control).
//!
//! Why: through burn's tensor operations one PPO minibatch of 512 samples through the 8 × 256 actor and
//! critic cost ~125–170 ms on two cores, most of it per-operation overhead (ELU alone is five unfused
//! operations forward; clipping and Adam about fourteen passes over the ~1 M parameters), while its matrix
//! work is ~3 GFLOP. Here every layer is one GEMM on the `gemm` crate into preallocated buffers, ELU and its
//! derivative are single passes, and clipping plus Adam one pass over flat parameter vectors; the actor and
//! the critic run on the two cores at once (their losses only add up).
//!
//! burn stays the model and the checkpoint format: [`FusedAgent::from_burn`] / [`FusedAgent::to_burn`]
//! convert at checkpoint boundaries with the same parameter ids, and the Adam state is written as burn's
//! optimizer record, so checkpoints written before and after this module read either way.
//!
//! | file | what |
//! |---|---|
//! | `kernels.rs` | GEMM, matrix-vector product, ELU, Adam: the only `unsafe` of the crate |
//! | `mlp.rs` | an MLP over a flat parameter vector: forward with activations kept, backward, inference |
//! | `agent.rs` | [`FusedAgent`]: actor (mean MLP + `log σ`) and critic, clipping + Adam, burn conversion |
//! | `reference.rs` | the same minibatch step through burn autodiff: what the tests and the learner benchmark compare with |

mod agent;
pub mod kernels;
pub mod mlp;
pub mod reference;

pub use agent::{ADAM_BETAS, ADAM_EPS, FusedAgent, ParamGroup, PolicyNet, ValueNet, net_from_burn};
pub use mlp::{InferBuffers, MlpShape, Net, Workspace};
