//! How each standard writes its call table: its states and its functions, each named once
//! (the macros below), and which states each function is legal in (the standard's
//! `legal_states`, one bit mask per function as the Reference FMUs' `fmi2Functions.c` and
//! `fmi3Functions.c` have it). The guard ([`super::guard`]) reads the table through
//! [`CallTable`] before any work is done.

/// A state of a standard's state machine, as its messages name it.
pub trait StateName: Copy {
    fn name(self) -> &'static str;
}

/// A standard's exported functions and where each is legal.
pub trait CallTable: Copy {
    type State: StateName;
    /// The exported C name.
    fn name(self) -> &'static str;
    fn is_legal_in(self, state: Self::State) -> bool;
    /// Added to the illegal-call message where the bare state would puzzle the reader.
    fn illegal_call_hint(self) -> &'static str;
}

/// A state machine: `enum State` (serde, in declaration order, so a state keeps its number
/// in serialized FMU states), its names as the standard writes them, `State::ALL`, and
/// `StateMask`, a set of states built at compile time by `mask(&[...])`.
macro_rules! state_machine {
    ($(#[$meta:meta])* $vis:vis enum $State:ident { $($(#[$doc:meta])* $variant:ident => $name:literal,)* }) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
        $vis enum $State { $($(#[$doc])* $variant,)* }

        impl $State {
            pub const ALL: &'static [$State] = &[$($State::$variant,)*];

            /// The state's name as the standard writes it.
            pub fn name(self) -> &'static str {
                match self { $($State::$variant => $name,)* }
            }

            const fn bit(self) -> u16 {
                1 << self as u16
            }
        }

        impl $crate::engine::table::StateName for $State {
            fn name(self) -> &'static str {
                $State::name(self)
            }
        }

        impl std::fmt::Display for $State {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        /// A set of states.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub struct StateMask(u16);

        impl StateMask {
            pub fn contains(self, state: $State) -> bool {
                self.0 & state.bit() != 0
            }
        }

        /// The set of `states`.
        #[allow(dead_code)]
        pub(crate) const fn mask(states: &[$State]) -> StateMask {
            let mut bits = 0;
            let mut i = 0;
            while i < states.len() {
                bits |= states[i].bit();
                i += 1;
            }
            StateMask(bits)
        }
    };
}

/// A standard's function list: `enum Function`, `Function::ALL` and each function's C name,
/// written once, and its [`CallTable`] over the standard's `$State`, which reads the
/// inherent `legal_states` (a `StateMask` per function) and `illegal_call_hint` the
/// standard writes beside it.
macro_rules! functions {
    ($State:ident; $(#[$meta:meta])* $($variant:ident => $name:literal,)*) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum Function { $($variant,)* }

        impl Function {
            pub const ALL: &'static [Function] = &[$(Function::$variant,)*];

            /// The exported C name.
            pub fn name(self) -> &'static str {
                match self { $(Function::$variant => $name,)* }
            }
        }

        impl $crate::engine::table::CallTable for Function {
            type State = $State;

            fn name(self) -> &'static str {
                Function::name(self)
            }

            #[inline(always)]
            fn is_legal_in(self, state: $State) -> bool {
                self.legal_states().contains(state)
            }

            fn illegal_call_hint(self) -> &'static str {
                Function::illegal_call_hint(self)
            }
        }
    };
}

pub(crate) use {functions, state_machine};
