(define (problem corridors-problem)
 (:domain corridors-domain)
 (:objects
   rover - robot
   r1 rgoal rstart - place
   c1 c2 c3 - corridor
 )
 (:init
              (enter_from c1 rstart)
              (leave_to c1 r1)
              (enter_from c2 r1)
              (leave_to c2 rgoal)
              (enter_from c3 r1)
              (leave_to c3 rgoal)
              (at rover rstart)
              (visited rstart)
              (= (crossing_cost c1 rstart) 0)
              (= (crossing_cost c2 r1) 3973)
              (= (crossing_cost c3 r1) 3869)
              (= (total-cost) 0)
 )
 (:goal (and 
           (at rover rgoal)
        )
 )
 (:metric minimize (total-cost))
)
