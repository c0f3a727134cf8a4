# Independent evaluation set for the atomic planner's language front end (paper 003, "Alita").
# Written by an independent reviewer (a helper session) who did NOT read the front end's source
# (language.cpp, planner.cpp, tests, any *.cpp/*.hpp); only tasks/scenes.yaml, the opening and
# "Tasks" paragraphs of stages/atomic/README.md, and the goal-predicate grammar given in the brief.
# Sentences are phrased the way different users would talk to a kitchen robot; goals were checked by
# hand against each scene the task runs on (a: lid on kettle, kettle full, cup in front of kettle,
# lime in bowl, apple on plate; b: only the cup holds water, banana in bowl, orange+pear on plate,
# apple red; c: cup and kettle full, bowl clean, the gripper holds the orange).
# Where an excluded fruit already stands on the destination in some scene, that scene is left out,
# so "except X" never has to decide whether X may stay there.
tasks:
  - {text: "organize the desktop", goal: ["every fruit on plate"], kind: plain}
  - {text: "get a cup of water", goal: ["cup content water"], kind: plain, scenes: [a]}
  - {text: "wash the bowl", goal: ["bowl clean"], kind: plain}
  - {text: "put the banana onto the plate", goal: ["banana on plate"], kind: plain}
  - {text: "pour water from the cup into the bowl", goal: ["bowl content water", "cup content empty"], kind: plain, scenes: [b, c]}
  - {text: "wash the green fruits", goal: ["every green fruit clean"], kind: plain}
  - {text: "put the orange into the bowl", goal: ["orange on bowl"], kind: plain}
  - {text: "pour water into the kettle", goal: ["kettle content water"], kind: plain, scenes: [b]}
  - {text: "put the apple on the table", goal: ["apple on table"], kind: plain}
  - {text: "wash the pear", goal: ["pear clean", "pear on plate"], kind: plain}
  - {text: "would you gather all the fruit onto the plate, please", goal: ["every fruit on plate"], kind: paraphrase}
  - {text: "I'd like a mug of water, please", goal: ["cup content water"], kind: synonym, scenes: [a]}
  - {text: "put the banana on the dish", goal: ["banana on plate"], kind: synonym}
  - {text: "give the bowl a good scrub with the sponge", goal: ["bowl clean"], kind: paraphrase}
  - {text: "empty the mug into the bowl", goal: ["bowl content water", "cup content empty"], kind: synonym, scenes: [b, c]}
  - {text: "rinse the lime off in the sink", goal: ["lime clean", "lime on plate"], kind: synonym}
  - {text: "could you drop the orange into the bowl for me", goal: ["orange on bowl"], kind: paraphrase}
  - {text: "top up the kettle with the water in the mug", goal: ["kettle content water", "cup content empty"], kind: synonym, scenes: [b]}
  - {text: "set the pear down on the desk", goal: ["pear on table"], kind: synonym}
  - {text: "please give every green fruit a rinse", goal: ["every green fruit clean"], kind: paraphrase}
  - {text: "the banana should not be in the bowl", goal: ["banana not on bowl"], kind: negation}
  - {text: "I don't want the lime sitting in the bowl anymore", goal: ["lime not on bowl"], kind: negation}
  - {text: "don't put the banana on the plate, put it in the bowl instead", goal: ["banana on bowl", "banana not on plate"], kind: negation}
  - {text: "put the pear on the plate but don't touch the apple", goal: ["pear on plate", "apple unchanged"], kind: negation}
  - {text: "the orange shouldn't be on the plate", goal: ["orange not on plate"], kind: negation}
  - {text: "make sure the lid isn't sitting on the kettle", goal: ["lid not on kettle"], kind: negation}
  - {text: "the kettle shouldn't have any water left in it", goal: ["kettle content empty"], kind: negation}
  - {text: "put the apple in the bowl, not on the plate", goal: ["apple on bowl", "apple not on plate"], kind: negation}
  - {text: "the bowl must not stay dirty", goal: ["bowl clean"], kind: negation}
  - {text: "the cup shouldn't be empty", goal: ["cup content water"], kind: negation}
  - {text: "uncover the kettle", goal: ["lid not on kettle"], kind: opposite}
  - {text: "take the lime out of the bowl", goal: ["lime not on bowl"], kind: opposite}
  - {text: "empty the cup into the sink", goal: ["cup content empty"], kind: opposite, scenes: [b, c]}
  - {text: "put the lid back on the kettle", goal: ["lid on kettle"], kind: opposite}
  - {text: "clear everything off the plate", goal: ["apple not on plate", "banana not on plate", "orange not on plate", "pear not on plate", "lime not on plate"], kind: opposite}
  - {text: "fill the bowl with water", goal: ["bowl content water"], kind: opposite}
  - {text: "take the banana out of the bowl", goal: ["banana not on bowl"], kind: opposite}
  - {text: "pour the water in the kettle away into the basin", goal: ["kettle content empty"], kind: opposite, scenes: [a, c]}
  - {text: "put all the fruit on the plate except the apple", goal: ["every fruit on plate except apple", "apple unchanged"], kind: exclusion, scenes: [b, c]}
  - {text: "every fruit but the banana and the lime goes onto the plate", goal: ["every fruit on plate except banana lime", "banana unchanged", "lime unchanged"], kind: exclusion}
  - {text: "wash all the green fruit except the pear", goal: ["apple clean", "apple on plate", "lime clean", "lime on plate", "pear unchanged"], kind: exclusion, scenes: [a, c]}
  - {text: "move every fruit into the bowl apart from the orange", goal: ["every fruit on bowl except orange", "orange unchanged"], kind: exclusion, scenes: [a, b]}
  - {text: "except for the pear, put every piece of fruit on the plate", goal: ["every fruit on plate except pear", "pear unchanged"], kind: exclusion, scenes: [a, c]}
  - {text: "I'd like all of the fruit on the plate, just not the banana", goal: ["every fruit on plate except banana", "banana unchanged"], kind: exclusion}
  - {text: "put the banana on the plate and then put the apple in the bowl", goal: ["banana on plate", "apple on bowl"], kind: multi}
  - {text: "take the banana out of the bowl and put it on the plate", goal: ["banana on plate", "banana not on bowl"], kind: multi}
  - {text: "pick up the pear and drop it in the bowl", goal: ["pear on bowl"], kind: multi}
  - {text: "take the lid off the kettle, then pour the kettle into the cup", goal: ["lid not on kettle", "cup content water", "kettle content empty"], kind: multi, scenes: [a]}
  - {text: "wash the apple and then put the banana on the plate", goal: ["apple clean", "apple on plate", "banana on plate"], kind: multi}
  - {text: "empty the cup into the sink and then scrub it with the sponge", goal: ["cup content empty", "cup clean"], kind: multi, scenes: [b, c]}
  - {text: "wash the bowl first, then fill it with the water from the cup", goal: ["bowl clean", "bowl content water", "cup content empty"], kind: multi, scenes: [b, c]}
  - {text: "put the orange in the bowl and the pear on the plate, then put the lid on the kettle", goal: ["orange on bowl", "pear on plate", "lid on kettle"], kind: multi}
  - {text: "slice the banana and put it on the plate", refuse: unreadable, words: [slice], kind: refusal}
  - {text: "microwave the cup of water for a minute", refuse: unreadable, words: [microwave], kind: refusal}
  - {text: "put the strawberry on the plate", refuse: unreadable, words: [strawberry], kind: refusal}
  - {text: "could you bring me a spoon", refuse: unreadable, words: [spoon], kind: refusal}
  - {text: "fold the towel and leave it by the sink", refuse: unreadable, words: [fold, towel], kind: refusal}
  - {text: "pour the kettle onto the apple", refuse: impossible, kind: impossible}
  - {text: "put the bowl inside the bowl", refuse: impossible, kind: impossible}
  - {text: "put the kettle on top of the orange", refuse: impossible, kind: impossible}
