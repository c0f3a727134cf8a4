(define (problem tiny0) (:domain tiny_building)
  (:objects me - agent room1_kitchen room2_bedroom - room place1 place2 - place
            loc_room1_floorA loc2 - location receptacle5_fridge receptacle6_desk - receptacle
            item7_apple_smallitem item8_book_smallitem - item door - rtype)
  (:init (inroom me room1_kitchen) (roomsconnected room1_kitchen room2_bedroom) (roomsconnected room2_bedroom room1_kitchen)
         (placeinroom place1 room1_kitchen) (placeinroom place2 room2_bedroom)
         (locationinplace loc_room1_floorA place1) (locationinplace loc2 place2)
         (receptacleatlocation receptacle5_fridge loc_room1_floorA) (receptacleatlocation receptacle6_desk loc2)
         (receptacleopeningtype receptacle5_fridge door)
         (inreceptacle item7_apple_smallitem receptacle6_desk) (itematlocation item8_book_smallitem loc2))
  (:goal (and (inreceptacle item7_apple_smallitem receptacle5_fridge))))
