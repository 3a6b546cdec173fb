"""Example tidy tasks: the paper's bottle case and a multi-object home (tests, benchmarks, demo)."""
from __future__ import annotations

from reasoner.planning.problem import Candidate, Door, Item, Spot, TidyTask


def bottle_task(*, shelf_occupied: bool = False, second_shelf: bool = False,
                door_open: bool = False) -> TidyTask:
    """The paper's case: a bottle on the coffee table belongs in the fridge (likely) or on
    the dining table (less likely). The robot starts away from both."""
    fridge_spots = ["fridge_shelf_1"] + (["fridge_shelf_2"] if second_shelf else [])
    spots = [Spot("coffee_table_top", "living_room"),
             Spot("dining_table_top", "dining_room")]
    spots += [Spot(s, "kitchen", accessible=door_open, operable=True,
                   occupied=shelf_occupied and s == "fridge_shelf_1") for s in fridge_spots]
    candidates = [Candidate.from_probability("fridge_shelf_1", 0.7),
                  Candidate.from_probability("dining_table_top", 0.1)]
    if second_shelf:
        candidates.append(Candidate.from_probability("fridge_shelf_2", 0.2))
    return TidyTask(
        robot="https://w3id.org/tidykb/id/robot", robot_location="start",
        items=(Item("https://w3id.org/tidykb/id/bottle_1", "coffee_table_top",
                    tuple(candidates), "Bottle"),),
        spots=tuple(spots),
        doors=(Door("fridge_door", "kitchen", tuple(fridge_spots), open=door_open),),
        name="bottle")


# class -> (candidate spots with probabilities); spots are listed in HOME_SPOTS.
_CLASS_PLACES = {
    "Bottle": [("fridge_shelf_1", 0.5), ("fridge_shelf_2", 0.3), ("dining_table_top", 0.1)],
    "Cup": [("cupboard_shelf_1", 0.6), ("cupboard_shelf_2", 0.3), ("sink_counter", 0.1)],
    "Book": [("bookshelf_1", 0.5), ("bookshelf_2", 0.4), ("desk_top", 0.1)],
    "Plate": [("cupboard_shelf_2", 0.5), ("cupboard_shelf_3", 0.4), ("sink_counter", 0.1)],
    "Apple": [("fruit_bowl", 0.7), ("fridge_shelf_3", 0.3)],
    "Remote": [("tv_stand", 0.8), ("coffee_table_top", 0.2)],
    "Toy": [("toy_box", 0.7), ("bookshelf_3", 0.3)],
}
HOME_SPOTS = {  # spot -> (location, door or None)
    "fridge_shelf_1": ("kitchen", "fridge_door"), "fridge_shelf_2": ("kitchen", "fridge_door"),
    "fridge_shelf_3": ("kitchen", "fridge_door"),
    "cupboard_shelf_1": ("kitchen_wall", "cupboard_door"),
    "cupboard_shelf_2": ("kitchen_wall", "cupboard_door"),
    "cupboard_shelf_3": ("kitchen_wall", "cupboard_door"),
    "sink_counter": ("kitchen", None), "dining_table_top": ("dining_room", None),
    "bookshelf_1": ("study", None), "bookshelf_2": ("study", None), "bookshelf_3": ("study", None),
    "desk_top": ("study", None), "fruit_bowl": ("dining_room", None),
    "tv_stand": ("living_room", None), "coffee_table_top": ("living_room", None),
    "toy_box": ("kids_room", None),
}
_CLUTTER = ["sofa_1", "sofa_2", "floor_1", "floor_2", "floor_3", "floor_4", "floor_5",
            "bed_1", "bed_2", "hall_bench"]
_CLUTTER_LOC = {"sofa_1": "living_room", "sofa_2": "living_room", "floor_1": "hall",
                "floor_2": "hall", "floor_3": "kids_room", "floor_4": "study",
                "floor_5": "bedroom", "bed_1": "bedroom", "bed_2": "bedroom",
                "hall_bench": "hall"}
_ORDER = ["Bottle", "Cup", "Book", "Plate", "Apple", "Remote", "Toy", "Cup", "Book", "Bottle"]


def multi_task(n: int) -> TidyTask:
    """n (<= 10) misplaced items of several classes lying around the home."""
    assert 1 <= n <= len(_ORDER)
    items = []
    for k, cls in enumerate(_ORDER[:n]):
        cands = tuple(Candidate.from_probability(s, p) for s, p in _CLASS_PLACES[cls])
        items.append(Item(f"{cls.lower()}_{k + 1}", _CLUTTER[k], cands, cls))
    spots = [Spot(s, loc, accessible=door is None, operable=door is not None)
             for s, (loc, door) in HOME_SPOTS.items()]
    spots += [Spot(s, _CLUTTER_LOC[s]) for s in _CLUTTER]
    doors = {}
    for s, (loc, door) in HOME_SPOTS.items():
        if door:
            doors.setdefault(door, (loc, []))[1].append(s)
    return TidyTask(robot="robot", robot_location="hall", items=tuple(items),
                    spots=tuple(spots),
                    doors=tuple(Door(d, loc, tuple(ss)) for d, (loc, ss) in doors.items()),
                    name=f"multi_{n}")
