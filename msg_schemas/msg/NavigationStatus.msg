# Navigation state, published reliable + transient-local so a late subscriber sees the last one.
uint8 STATE_IDLE=0
uint8 STATE_LOOKING_AROUND=1
uint8 STATE_GOING_TO_CANDIDATE=2
uint8 STATE_VERIFYING=3
uint8 STATE_EXPLORING=4
uint8 STATE_RANDOM_WALK=5
uint8 STATE_DONE=6
# Looking around from a viewpoint over explored space not yet seen closely enough to
# recognise the goal (no frontier and no memory candidate left).
uint8 STATE_SEARCHING=7

std_msgs/Header header
uint8 state
string state_name
string goal_id
string goal
uint32 steps
# Metres travelled since the goal was accepted.
float32 path_length
uint32 candidates_tried
uint32 frontiers_tried
# True when the goal was reached through an entry already in memory when it was requested.
bool memory_used
# "" until the goal ends; with STATE_DONE how it ended (GoalOutcome of
# oval_ros.navigation.goal_runner): "stopped", "cancelled", "step_budget_exhausted" or "error"
# (message says why).
string outcome
string message
# What the goal was understood as, once the memory node resolved it: the resolved goal first,
# then its synonyms; the layers that supplied them (e.g. "lexicon", "parsed", "wordnet");
# the modifiers kept as preferences ("green", "kitchen": candidates holding them go first);
# goal_known is false when no layer knew the goal (searched for as typed, open vocabulary).
string[] terms
string[] term_sources
string[] modifiers
bool goal_known
# An ambiguous resolution's competing concepts (all searched for; a STOP needs the typed
# goal's own evidence), empty when the goal resolved to one concept.
string[] competing_concepts
