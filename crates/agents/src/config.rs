//! Hyperparameters: the settings every off-policy algorithm here shares ([`CommonConfig`]),
//! and the [`hyperparameters!`](crate::hyperparameters) macro that declares a config with a
//! default and a one-line doc per field, as CleanRL's `Args` dataclasses do.

/// Declares an algorithm's config: [`tb_util::settings!`] (each field with a one-line doc and
/// a default; the struct, its `Default`, `fields()` and the unknown-key check), named for this
/// crate's serde so that a plug-in crate needs no serde of its own. With a first `#[flatten]`
/// [`CommonConfig`] field, the macro also implements
/// [`Hyperparameters`](crate::config::Hyperparameters), which
/// [`Algorithm::Config`](crate::Algorithm::Config) needs.
///
/// ```
/// tb_agents::hyperparameters! {
///     /// My algorithm's settings.
///     pub struct MyConfig {
///         #[flatten]
///         pub common: tb_agents::CommonConfig = tb_agents::CommonConfig::default(),
///         /// Temperature of the softmax.
///         pub temperature: f64 = 1.0,
///     }
/// }
/// let c = MyConfig::default();
/// assert_eq!(c.temperature, 1.0);
/// assert_eq!(MyConfig::fields().last(), Some(&("temperature", "Temperature of the softmax.")));
/// ```
#[macro_export]
macro_rules! hyperparameters {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( #[flatten] pub $shared:ident : $shared_ty:ty = $shared_default:expr, )?
            $( #[doc = $doc:literal] pub $field:ident : $ty:ty = $default:expr, )*
        }
    ) => {
        // No `deny_unknown_fields`: serde does not support it with `flatten`; the registry
        // checks field names with `Settings::check_keys` before deserialising.
        $crate::__util::settings! {
            $(#[$meta])*
            #[serde(crate = "tb_agents::__serde")]
            pub struct $name {
                $( #[flatten] pub $shared : $shared_ty = $shared_default, )?
                $( #[doc = $doc] pub $field : $ty = $default, )*
            }
        }

        $(
            impl $crate::config::Hyperparameters for $name {
                fn common(&self) -> &$crate::CommonConfig {
                    &self.$shared
                }
                fn common_mut(&mut self) -> &mut $crate::CommonConfig {
                    &mut self.$shared
                }
            }
        )?
    };
}

/// What an algorithm's config gives the registry: its field docs and its shared settings. The
/// [`hyperparameters!`](crate::hyperparameters) macro implements it for every config with a
/// `#[flatten]` [`CommonConfig`] field.
pub trait Hyperparameters: tb_util::settings::Settings {
    /// The shared settings.
    fn common(&self) -> &CommonConfig;
    /// The shared settings, mutable (the plan scales `start_steps`).
    fn common_mut(&mut self) -> &mut CommonConfig;
}

hyperparameters! {
    /// What every algorithm here shares; defaults are the TD3 paper's (sfujim's `main.py` and
    /// `TD3.py` at the paper's commit). Each algorithm validates it with [`CommonConfig::problems`].
    pub struct CommonConfig {
        /// Hidden layer widths of the actor and of each critic.
        pub hidden: Vec<usize> = vec![400, 300],
        /// Adam learning rate of the actor (policy).
        pub actor_lr: f64 = 1e-3,
        /// Adam learning rate of the critics.
        pub critic_lr: f64 = 1e-3,
        /// Transitions per mini-batch.
        pub batch_size: usize = 100,
        /// Soft target update rate: target = tau * online + (1 - tau) * target.
        pub tau: f64 = 0.005,
        /// Discount factor.
        pub gamma: f64 = 0.99,
        /// Exploration noise std, as a fraction of max_action (deterministic policies).
        pub expl_noise: f64 = 0.1,
        /// Environment steps of uniform random actions before the policy acts.
        pub start_steps: u64 = 1000,
        /// Replay capacity; null keeps every transition (the TD3 paper).
        pub buffer_capacity: Option<usize> = None,
        /// Check all weights for NaN/inf every this many iterations (0: never; losses always are).
        pub check_weights_every: u64 = 1000,
    }
}

/// The widest hidden layer allowed: 16384 units, whose 16384 x 16384 weights take 1 GiB.
pub const MAX_WIDTH: usize = 16_384;
/// The most hidden layers allowed.
pub const MAX_LAYERS: usize = 16;
/// The largest mini-batch allowed.
pub const MAX_BATCH: usize = 1 << 20;

impl CommonConfig {
    /// sfujim/TD3 HEAD's sizes: 256-256 nets, lr 3e-4, batch 256, 25k random steps, 1e6 buffer.
    pub fn sfujim_head() -> Self {
        CommonConfig {
            hidden: vec![256, 256],
            actor_lr: 3e-4,
            critic_lr: 3e-4,
            batch_size: 256,
            start_steps: 25_000,
            buffer_capacity: Some(1_000_000),
            ..Self::default()
        }
    }

    /// Every out-of-range value, as messages naming the field.
    pub fn problems(&self) -> Vec<String> {
        let mut p = Vec::new();
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            p.push(format!(
                "hidden must be a non-empty list of positive widths, got {:?}",
                self.hidden
            ));
        }
        if self.hidden.len() > MAX_LAYERS || self.hidden.iter().any(|&w| w > MAX_WIDTH) {
            p.push(format!(
                "hidden = {:?}: at most {MAX_LAYERS} layers of at most {MAX_WIDTH} units each",
                self.hidden
            ));
        }
        if self.batch_size > MAX_BATCH {
            p.push(format!("batch_size = {} is over the limit of {MAX_BATCH}", self.batch_size));
        }
        for (name, lr) in [("actor_lr", self.actor_lr), ("critic_lr", self.critic_lr)] {
            if !(lr > 0.0 && lr.is_finite()) {
                p.push(format!("{name} must be positive, got {lr}"));
            }
        }
        if self.batch_size == 0 {
            p.push("batch_size must be >= 1".into());
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            p.push(format!("tau must be in (0, 1], got {}", self.tau));
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            p.push(format!("gamma must be in [0, 1], got {}", self.gamma));
        }
        non_negative(&mut p, "expl_noise", self.expl_noise);
        if self.buffer_capacity == Some(0) {
            p.push("buffer_capacity must be positive or null (unbounded)".into());
        }
        p
    }
}

/// Pushes a problem unless `value >= 0` (NaN is a problem too).
pub fn non_negative(problems: &mut Vec<String>, name: &str, value: f64) {
    if value.is_nan() || value < 0.0 {
        problems.push(format!("{name} must be >= 0, got {value}"));
    }
}
