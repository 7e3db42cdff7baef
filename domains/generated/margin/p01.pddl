(define (problem corridors-problem)
 (:domain corridors-domain)
 (:objects
   rover - robot
   r1 r2 rgoal rstart - place
   c1 c2 c3 c4 - corridor
 )
 (:init
              (enter_from c1 rstart)
              (leave_to c1 r1)
              (enter_from c2 r1)
              (leave_to c2 r2)
              (enter_from c3 r1)
              (leave_to c3 r2)
              (enter_from c4 r2)
              (leave_to c4 rgoal)
              (at rover rstart)
              (visited rstart)
              (= (crossing_cost c1 rstart) 2318)
              (= (crossing_cost c2 r1) 20131)
              (= (crossing_cost c3 r1) 21216)
              (= (crossing_cost c4 r2) 4346)
              (= (total-cost) 0)
 )
 (:goal (and 
           (at rover rgoal)
        )
 )
 (:metric minimize (total-cost))
)
